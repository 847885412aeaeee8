//! The paper's avatar: canonical Gaussian avatar on the body surface, static backbones (projective, PLY import), the Garment Labeling Module and the garment asset format.
