//! Writing animations: GIF, MP4 (through `ffmpeg` when it is on PATH) or a folder of PNGs.
//! Outputs appear only when complete: GIFs are encoded in memory and written atomically, MP4s
//! and folders are assembled beside the target and renamed into place.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::error::{AvatarError, Result};

/// The kind of animation output, from the path's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputKind {
    /// `.gif`
    Gif,
    /// `.mp4`
    Mp4,
    /// Anything else: a folder of `frame_00000.png` ...
    Dir,
}

impl OutputKind {
    /// From the path's extension.
    pub fn of(path: &Path) -> OutputKind {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref()
        {
            Some("gif") => OutputKind::Gif,
            Some("mp4") => OutputKind::Mp4,
            _ => OutputKind::Dir,
        }
    }
}

/// True when an `ffmpeg` binary runs.
pub fn ffmpeg_available() -> bool {
    Command::new("ffmpeg")
        .arg("-version")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

/// Checks that `path` can be written: its parent is an existing, writable folder, and it is
/// not itself a folder (for files) or a non-empty folder / a file (for folder outputs).
pub fn check_writable(path: &Path, kind: OutputKind) -> Result<()> {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !parent.is_dir() {
        return Err(AvatarError::format(
            path,
            format!(
                "cannot write here: the folder {} does not exist",
                parent.display()
            ),
        ));
    }
    let probe = parent.join(format!(".forwardrobe-probe-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| {
        AvatarError::format(path, format!("cannot write into {}: {e}", parent.display()))
    })?;
    let _ = std::fs::remove_file(&probe);
    match kind {
        OutputKind::Dir => {
            if path.is_file() {
                return Err(AvatarError::format(
                    path,
                    "is a file; a folder output needs a folder name (or use .gif / .mp4)",
                ));
            }
            if path.is_dir()
                && std::fs::read_dir(path)
                    .map(|mut d| d.next().is_some())
                    .unwrap_or(true)
            {
                return Err(AvatarError::format(path, "folder exists and is not empty"));
            }
        }
        _ => {
            if path.is_dir() {
                return Err(AvatarError::format(
                    path,
                    "is a folder, expected a file name",
                ));
            }
        }
    }
    Ok(())
}

/// Encodes RGB8 frames (`w * h * 3` bytes each) as a looping GIF at `fps`.
pub fn encode_gif(frames: &[Vec<u8>], w: u16, h: u16, fps: f32) -> Result<Vec<u8>> {
    let mut buf = Vec::new();
    {
        let bad = |e: gif::EncodingError| AvatarError::Invalid(format!("GIF encoding: {e}"));
        let mut enc = gif::Encoder::new(&mut buf, w, h, &[]).map_err(bad)?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(bad)?;
        let delay = (100.0 / fps.max(1.0)).round().max(2.0) as u16;
        for f in frames {
            let mut fr = gif::Frame::from_rgb_speed(w, h, f, 20);
            fr.delay = delay;
            enc.write_frame(&fr).map_err(bad)?;
        }
    }
    Ok(buf)
}

/// Number of frames in a GIF file's bytes.
pub fn gif_frame_count(bytes: &[u8]) -> Result<usize> {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut dec = opts
        .read_info(bytes)
        .map_err(|e| AvatarError::Invalid(format!("GIF decoding: {e}")))?;
    let mut n = 0;
    while dec
        .read_next_frame()
        .map_err(|e| AvatarError::Invalid(format!("GIF decoding: {e}")))?
        .is_some()
    {
        n += 1;
    }
    Ok(n)
}

fn png_bytes(rgb: &[u8], w: u32, h: u32, path: &Path) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let mut buf = Vec::new();
    image::codecs::png::PngEncoder::new(&mut buf)
        .write_image(rgb, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| AvatarError::format(path, format!("PNG encoding: {e}")))?;
    Ok(buf)
}

/// Writes `frames` (RGB8, `w x h`) to `path` as `kind`. An MP4 without `ffmpeg` fails with a
/// message saying so (the caller may fall back to GIF). Returns the path written.
pub fn write_animation(
    path: &Path,
    kind: OutputKind,
    frames: &[Vec<u8>],
    w: u32,
    h: u32,
    fps: f32,
) -> Result<PathBuf> {
    check_writable(path, kind)?;
    match kind {
        OutputKind::Gif => {
            if w > u16::MAX as u32 || h > u16::MAX as u32 {
                return Err(AvatarError::format(path, "frame too large for GIF"));
            }
            let bytes = encode_gif(frames, w as u16, h as u16, fps)?;
            render::write_atomic(path, &bytes)?;
        }
        OutputKind::Dir | OutputKind::Mp4 => {
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "frames".into());
            let tmp = path.with_file_name(format!(".{name}.partial-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&tmp);
            std::fs::create_dir_all(&tmp).map_err(|e| AvatarError::io(&tmp, e))?;
            let res = (|| {
                for (k, f) in frames.iter().enumerate() {
                    let p = tmp.join(format!("frame_{k:05}.png"));
                    std::fs::write(&p, png_bytes(f, w, h, &p)?)
                        .map_err(|e| AvatarError::io(&p, e))?;
                }
                if kind == OutputKind::Dir {
                    if path.is_dir() {
                        std::fs::remove_dir(path).map_err(|e| AvatarError::io(path, e))?;
                    }
                    std::fs::rename(&tmp, path).map_err(|e| AvatarError::io(path, e))?;
                    return Ok(());
                }
                if !ffmpeg_available() {
                    return Err(AvatarError::format(
                        path,
                        "MP4 output needs `ffmpeg` on PATH, and none was found (write a .gif instead)",
                    ));
                }
                let out_tmp = tmp.join("out.mp4");
                let status = Command::new("ffmpeg")
                    .args(["-y", "-loglevel", "error", "-framerate"])
                    .arg(format!("{fps}"))
                    .arg("-i")
                    .arg(tmp.join("frame_%05d.png"))
                    .args(["-c:v", "libx264", "-pix_fmt", "yuv420p", "-vf"])
                    .arg("pad=ceil(iw/2)*2:ceil(ih/2)*2")
                    .arg(&out_tmp)
                    .status()
                    .map_err(|e| AvatarError::io(path, e))?;
                if !status.success() {
                    return Err(AvatarError::format(
                        path,
                        format!("ffmpeg failed ({status})"),
                    ));
                }
                std::fs::rename(&out_tmp, path).map_err(|e| AvatarError::io(path, e))?;
                Ok(())
            })();
            if kind == OutputKind::Mp4 || res.is_err() {
                let _ = std::fs::remove_dir_all(&tmp);
            }
            res?;
        }
    }
    Ok(path.to_path_buf())
}
