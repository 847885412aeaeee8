//! Image-side priors: person parsing with the MediaPipe pose model, body fit, garment mask and garment description.
