//! Bounded reads of user-supplied files, and the one check for non-finite values in what they
//! hold: a device (`/dev/zero`), a folder or a file larger than any valid input is refused
//! before a byte is read, and NaN or infinite numbers are reported by count and first index.

use std::io::Read;
use std::path::Path;

/// Reads the regular file at `path`, refusing anything else and files over `max_bytes`
/// (`InvalidInput`, saying which). The read itself is bounded too, so a file that grows while it
/// is read cannot exceed the bound.
pub fn read_regular(path: &Path, max_bytes: u64) -> std::io::Result<Vec<u8>> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file",
        ));
    }
    if meta.len() > max_bytes {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{} bytes, more than the {max_bytes} accepted", meta.len()),
        ));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(path)?
        .take(max_bytes + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max_bytes {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("grew beyond the {max_bytes} bytes accepted while being read"),
        ));
    }
    Ok(bytes)
}

/// `dir/name` for a name read from a dataset file, refused (with the reason) unless it stays
/// inside `dir`: no absolute path, no `..`, and, when it exists, no link leading out.
pub fn inside(dir: &Path, name: &str) -> Result<std::path::PathBuf, String> {
    use std::path::Component;
    let rel = Path::new(name);
    if name.is_empty() || !rel.components().all(|c| matches!(c, Component::Normal(_))) {
        return Err(format!(
            "{name:?} is not a folder name inside the dataset (no absolute paths or '..')"
        ));
    }
    let path = dir.join(rel);
    if let (Ok(real), Ok(root)) = (path.canonicalize(), dir.canonicalize()) {
        if !real.starts_with(&root) {
            return Err(format!(
                "{name:?} leads outside the dataset (to {})",
                real.display()
            ));
        }
    }
    Ok(path)
}

/// A checksum of named byte blocks (FNV-1a, 64 bit, over each name, its length and its bytes in
/// the order given), as 16 hex digits: what `.fwr`, `.fwg` and `.ckpt` files store to catch a
/// flipped byte. Not a defence against a deliberate forgery.
pub fn checksum<'a>(blocks: impl IntoIterator<Item = (&'a str, &'a [u8])>) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for (name, bytes) in blocks {
        eat(name.as_bytes());
        eat(&(bytes.len() as u64).to_le_bytes());
        eat(bytes);
    }
    format!("{h:016x}")
}

/// The checksum of every tensor of a safetensors file (sorted by name), as [`checksum`]
/// computes it.
pub fn tensors_checksum(tensors: &[(String, &[u8])]) -> String {
    let mut sorted: Vec<&(String, &[u8])> = tensors.iter().collect();
    sorted.sort_by(|a, b| a.0.cmp(&b.0));
    checksum(sorted.into_iter().map(|(n, b)| (n.as_str(), *b)))
}

/// Checks the `stored` checksum against [`tensors_checksum`] of `tensors`; the error says both.
pub fn verify_tensors_checksum(tensors: &[(String, &[u8])], stored: &str) -> Result<(), String> {
    let sum = tensors_checksum(tensors);
    if sum == stored {
        Ok(())
    } else {
        Err(format!(
            "checksum {sum} does not match the stored {stored}: the file is corrupt"
        ))
    }
}

/// The non-finite values of a sequence: how many, and the index of the first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NonFinite {
    /// Number of NaN or infinite values.
    pub count: usize,
    /// Index of the first.
    pub first: usize,
}

/// The NaN or infinite values among `values`, `None` when all are finite.
pub fn non_finite(values: impl IntoIterator<Item = f32>) -> Option<NonFinite> {
    let mut found: Option<NonFinite> = None;
    for (i, v) in values.into_iter().enumerate() {
        if !v.is_finite() {
            match &mut found {
                Some(f) => f.count += 1,
                None => found = Some(NonFinite { count: 1, first: i }),
            }
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_checksum_sees_one_flipped_bit_and_the_order_of_names() {
        let a = [("x", &[1u8, 2, 3][..]), ("y", &[4u8][..])];
        let mut flipped = *b"\x01\x02\x07";
        let b = [("x", &flipped[..]), ("y", &[4u8][..])];
        assert_ne!(checksum(a), checksum(b));
        flipped[2] = 3;
        assert_eq!(
            checksum(a),
            checksum([("x", &flipped[..]), ("y", &[4u8][..])])
        );
        // Moving a byte from one block to the next changes it too (lengths are hashed).
        assert_ne!(
            checksum([("x", &[1u8, 2][..]), ("y", &[3u8][..])]),
            checksum([("x", &[1u8][..]), ("y", &[2u8, 3][..])])
        );
    }

    #[test]
    fn non_finite_values_are_counted_from_the_first() {
        assert_eq!(non_finite([1.0, 2.0]), None);
        assert_eq!(
            non_finite([1.0, f32::NAN, 3.0, f32::INFINITY]),
            Some(NonFinite { count: 2, first: 1 })
        );
    }

    #[cfg(unix)]
    #[test]
    fn dataset_names_stay_inside_the_dataset() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("a")).unwrap();
        assert_eq!(inside(dir.path(), "a").unwrap(), dir.path().join("a"));
        assert!(
            inside(dir.path(), "a/b").is_ok(),
            "nested names inside are fine"
        );
        for bad in ["/etc", "../x", "a/../../x", "", "."] {
            assert!(inside(dir.path(), bad).is_err(), "{bad:?}");
        }
        std::os::unix::fs::symlink("/etc", dir.path().join("out")).unwrap();
        let e = inside(dir.path(), "out").unwrap_err();
        assert!(e.contains("outside"), "{e}");
    }

    #[cfg(unix)]
    #[test]
    fn devices_folders_and_big_files_are_refused_before_reading() {
        let t = std::time::Instant::now();
        let e = read_regular(Path::new("/dev/zero"), 1 << 20).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
        assert!(t.elapsed().as_secs() < 1);
        let dir = tempfile::tempdir().unwrap();
        assert!(read_regular(dir.path(), 1 << 20).is_err());
        let f = dir.path().join("big.bin");
        std::fs::write(&f, vec![0u8; 2048]).unwrap();
        let e = read_regular(&f, 1024).unwrap_err();
        assert!(e.to_string().contains("2048 bytes"), "{e}");
        assert_eq!(read_regular(&f, 4096).unwrap().len(), 2048);
    }
}
