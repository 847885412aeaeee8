//! The semantic code f_sem of a garment description tau: ids in fixed vocabularies (each with
//! an "other" entry, so unseen words still map somewhere) and the skirt-like flag.
//!
//! The vocabularies are copied here, not borrowed from `vision`, so that a checkpoint's
//! embedding rows keep their meaning when the describers learn new words.

use vision::describe::GarmentDescription;

/// Garment categories (vision's list).
pub const CATEGORY_VOCAB: [&str; 9] = [
    "skirt", "dress", "trousers", "shorts", "top", "jumpsuit", "jacket", "coat", "other",
];
/// Colour names (vision's palette) and "other".
pub const COLOUR_VOCAB: [&str; 27] = [
    "black",
    "white",
    "cream",
    "light grey",
    "grey",
    "dark grey",
    "red",
    "burgundy",
    "pink",
    "orange",
    "yellow",
    "beige",
    "brown",
    "khaki",
    "olive",
    "green",
    "dark green",
    "teal",
    "light blue",
    "blue",
    "navy blue",
    "denim blue",
    "purple",
    "lavender",
    "gold",
    "magenta",
    "other",
];
/// Textures and "other".
pub const TEXTURE_VOCAB: [&str; 6] = [
    "solid",
    "striped",
    "checked",
    "dotted",
    "patterned",
    "other",
];
/// Materials (synth's and common VLM answers) and "other".
pub const MATERIAL_VOCAB: [&str; 9] = [
    "unknown",
    "cotton",
    "denim",
    "silk",
    "wool",
    "linen",
    "leather",
    "polyester",
    "other",
];
/// Lengths ("none" for tops) and "other".
pub const LENGTH_VOCAB: [&str; 6] = ["none", "mini", "knee", "midi", "ankle", "other"];

/// Size of the semantic input vector: one-hot blocks of the five vocabularies and the
/// skirt-like flag.
pub const SEMANTIC_DIM: usize = CATEGORY_VOCAB.len()
    + COLOUR_VOCAB.len()
    + TEXTURE_VOCAB.len()
    + MATERIAL_VOCAB.len()
    + LENGTH_VOCAB.len()
    + 1;

/// Ids of a description's words in the fixed vocabularies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SemanticCode {
    /// Index into [`CATEGORY_VOCAB`].
    pub category: usize,
    /// Index into [`COLOUR_VOCAB`].
    pub colour: usize,
    /// Index into [`TEXTURE_VOCAB`].
    pub texture: usize,
    /// Index into [`MATERIAL_VOCAB`].
    pub material: usize,
    /// Index into [`LENGTH_VOCAB`].
    pub length: usize,
    /// Whether the garment spans the legs (skirts, dresses).
    pub skirt_like: bool,
}

/// Index of `word` (trimmed, lower case) in `vocab`, or of its last entry ("other").
fn lookup(vocab: &[&str], word: &str) -> usize {
    let w = word.trim().to_ascii_lowercase();
    vocab
        .iter()
        .position(|v| *v == w)
        .unwrap_or(vocab.len() - 1)
}

impl Default for SemanticCode {
    /// "other" everywhere, material "unknown", length "none", not skirt-like.
    fn default() -> Self {
        SemanticCode {
            category: CATEGORY_VOCAB.len() - 1,
            colour: COLOUR_VOCAB.len() - 1,
            texture: TEXTURE_VOCAB.len() - 1,
            material: 0,
            length: 0,
            skirt_like: false,
        }
    }
}

impl SemanticCode {
    /// The code of a description; words outside the vocabularies map to "other".
    pub fn from_description(d: &GarmentDescription) -> Self {
        SemanticCode {
            category: lookup(&CATEGORY_VOCAB, &d.category),
            colour: lookup(&COLOUR_VOCAB, &d.colour),
            texture: lookup(&TEXTURE_VOCAB, &d.texture),
            material: lookup(&MATERIAL_VOCAB, &d.material),
            length: lookup(&LENGTH_VOCAB, d.length.as_deref().unwrap_or("none")),
            skirt_like: d.skirt_like,
        }
    }

    /// Positions of the set entries in the [`SEMANTIC_DIM`] input vector (ids clamped to
    /// their vocabularies).
    pub fn active(&self) -> Vec<usize> {
        let sizes = [
            CATEGORY_VOCAB.len(),
            COLOUR_VOCAB.len(),
            TEXTURE_VOCAB.len(),
            MATERIAL_VOCAB.len(),
            LENGTH_VOCAB.len(),
        ];
        let ids = [
            self.category,
            self.colour,
            self.texture,
            self.material,
            self.length,
        ];
        let mut out = Vec::with_capacity(6);
        let mut base = 0;
        for (id, size) in ids.iter().zip(sizes) {
            out.push(base + (*id).min(size - 1));
            base += size;
        }
        if self.skirt_like {
            out.push(base);
        }
        out
    }

    /// The multi-hot input vector (length [`SEMANTIC_DIM`]).
    pub fn to_vector(&self) -> Vec<f32> {
        let mut v = vec![0.0; SEMANTIC_DIM];
        for i in self.active() {
            v[i] = 1.0;
        }
        v
    }
}
