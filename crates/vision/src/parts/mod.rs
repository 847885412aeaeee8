//! Body-part maps: the posed body mesh rasterised into the image and labelled by body part.
//!
//! Each pixel covered by the body gets the part of its visible vertex with the largest
//! barycentric weight; a vertex's part comes from its dominant skinning joint (and, for the
//! head, from where it sits on the rest-pose head: face in front, head top/back behind).

mod label;
mod map;

pub use label::{vertex_parts, BodyPart};
pub use map::{crotch_vertex, part_map, part_map_with_joints, PartMap, NO_JOINT};
