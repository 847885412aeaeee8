//! 3DGS PLY files in the INRIA layout: x y z nx ny nz f_dc_0..2 f_rest_* opacity scale_0..2
//! rot_0..3, binary, f_rest channel-major. Reading accepts extra and reordered properties,
//! doubles, big-endian files and elements before `vertex`.

use std::path::Path;

use crate::cloud::GaussianCloud;
use crate::error::{RenderError, Result};

#[derive(Clone, Copy, Debug, PartialEq)]
enum Ty {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Ty {
    fn parse(s: &str) -> Option<Ty> {
        Some(match s {
            "char" | "int8" => Ty::I8,
            "uchar" | "uint8" => Ty::U8,
            "short" | "int16" => Ty::I16,
            "ushort" | "uint16" => Ty::U16,
            "int" | "int32" => Ty::I32,
            "uint" | "uint32" => Ty::U32,
            "float" | "float32" => Ty::F32,
            "double" | "float64" => Ty::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Ty::I8 | Ty::U8 => 1,
            Ty::I16 | Ty::U16 => 2,
            Ty::I32 | Ty::U32 | Ty::F32 => 4,
            Ty::F64 => 8,
        }
    }
}

#[derive(Clone, Debug)]
struct Prop {
    name: String,
    ty: Ty,
    /// Count type for list properties.
    list: Option<Ty>,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Prop>,
}

struct Header {
    big_endian: bool,
    elements: Vec<Element>,
    body_start: usize,
}

fn perr(path: &Path, msg: impl Into<String>) -> RenderError {
    RenderError::Ply {
        path: path.to_path_buf(),
        msg: msg.into(),
    }
}

fn parse_header(path: &Path, bytes: &[u8]) -> Result<Header> {
    let limit = bytes.len().min(1 << 20);
    let needle = b"end_header";
    let pos = bytes[..limit]
        .windows(needle.len())
        .position(|w| w == needle)
        .ok_or_else(|| {
            perr(
                path,
                "no 'end_header' line in the first 1 MiB (not a PLY file?)",
            )
        })?;
    let mut body_start = pos + needle.len();
    if bytes.get(body_start) == Some(&b'\r') {
        body_start += 1;
    }
    if bytes.get(body_start) != Some(&b'\n') {
        return Err(perr(path, "'end_header' must be followed by a newline"));
    }
    body_start += 1;
    let text =
        std::str::from_utf8(&bytes[..pos]).map_err(|_| perr(path, "header is not ASCII text"))?;
    let mut lines = text.lines().map(str::trim_end);
    if lines.next() != Some("ply") {
        return Err(perr(path, "first line must be 'ply'"));
    }
    let mut big_endian = None;
    let mut elements: Vec<Element> = Vec::new();
    for (no, line) in lines.enumerate() {
        let lineno = no + 2;
        let mut it = line.split_whitespace();
        match it.next() {
            None | Some("comment") | Some("obj_info") => {}
            Some("format") => {
                big_endian = Some(match it.next() {
                    Some("binary_little_endian") => false,
                    Some("binary_big_endian") => true,
                    Some("ascii") => {
                        return Err(perr(
                            path,
                            "ASCII PLY is not supported (expected binary_little_endian)",
                        ))
                    }
                    other => {
                        return Err(perr(
                            path,
                            format!("header line {lineno}: unknown format {other:?}"),
                        ))
                    }
                });
            }
            Some("element") => {
                let name = it.next().ok_or_else(|| {
                    perr(
                        path,
                        format!("header line {lineno}: 'element' without a name"),
                    )
                })?;
                let count = it
                    .next()
                    .and_then(|c| c.parse::<usize>().ok())
                    .ok_or_else(|| {
                        perr(
                            path,
                            format!(
                                "header line {lineno}: element '{name}' needs a non-negative count"
                            ),
                        )
                    })?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            Some("property") => {
                let el = elements.last_mut().ok_or_else(|| {
                    perr(
                        path,
                        format!("header line {lineno}: 'property' before any 'element'"),
                    )
                })?;
                let words: Vec<&str> = it.collect();
                let bad_ty = |t: &str| {
                    perr(
                        path,
                        format!("header line {lineno}: unknown property type '{t}'"),
                    )
                };
                let prop = match words.as_slice() {
                    ["list", ct, ty, name] => Prop {
                        name: name.to_string(),
                        ty: Ty::parse(ty).ok_or_else(|| bad_ty(ty))?,
                        list: Some(Ty::parse(ct).ok_or_else(|| bad_ty(ct))?),
                    },
                    [ty, name] => Prop {
                        name: name.to_string(),
                        ty: Ty::parse(ty).ok_or_else(|| bad_ty(ty))?,
                        list: None,
                    },
                    _ => {
                        return Err(perr(
                            path,
                            format!("header line {lineno}: malformed property line '{line}'"),
                        ))
                    }
                };
                el.props.push(prop);
            }
            Some(other) => {
                return Err(perr(
                    path,
                    format!("header line {lineno}: unknown keyword '{other}'"),
                ))
            }
        }
    }
    let big_endian = big_endian.ok_or_else(|| perr(path, "no 'format' line in the header"))?;
    Ok(Header {
        big_endian,
        elements,
        body_start,
    })
}

fn read_scalar(b: &[u8], ty: Ty, be: bool) -> f64 {
    macro_rules! rd {
        ($t:ty, $n:expr) => {{
            let mut a = [0u8; $n];
            a.copy_from_slice(&b[..$n]);
            (if be {
                <$t>::from_be_bytes(a)
            } else {
                <$t>::from_le_bytes(a)
            }) as f64
        }};
    }
    match ty {
        Ty::I8 => b[0] as i8 as f64,
        Ty::U8 => b[0] as f64,
        Ty::I16 => rd!(i16, 2),
        Ty::U16 => rd!(u16, 2),
        Ty::I32 => rd!(i32, 4),
        Ty::U32 => rd!(u32, 4),
        Ty::F32 => rd!(f32, 4),
        Ty::F64 => rd!(f64, 8),
    }
}

/// Bytes of element `el` starting at `off`, walking list properties.
fn skip_element(path: &Path, bytes: &[u8], off: usize, el: &Element, be: bool) -> Result<usize> {
    let truncated = || perr(path, format!("body truncated inside element '{}'", el.name));
    let mut o = off;
    if el.props.iter().all(|p| p.list.is_none()) {
        let row: usize = el.props.iter().map(|p| p.ty.size()).sum();
        let len = row.checked_mul(el.count).ok_or_else(truncated)?;
        return if o + len <= bytes.len() {
            Ok(o + len)
        } else {
            Err(truncated())
        };
    }
    for _ in 0..el.count {
        for p in &el.props {
            match p.list {
                None => o += p.ty.size(),
                Some(ct) => {
                    let s = bytes.get(o..o + ct.size()).ok_or_else(truncated)?;
                    let n = read_scalar(s, ct, be);
                    if !(n >= 0.0) {
                        return Err(perr(
                            path,
                            format!("negative list length in element '{}'", el.name),
                        ));
                    }
                    o += ct.size() + n as usize * p.ty.size();
                }
            }
            if o > bytes.len() {
                return Err(truncated());
            }
        }
    }
    Ok(o)
}

/// Largest PLY file read, bytes (16M Gaussians of SH degree 3, with room to spare).
pub const MAX_PLY_BYTES: u64 = 4 << 30;

/// Reads a 3DGS PLY file (a regular file of at most [`MAX_PLY_BYTES`]).
pub fn read_ply(path: &Path) -> Result<GaussianCloud> {
    let bytes =
        common::files::read_regular(path, MAX_PLY_BYTES).map_err(|source| RenderError::Io {
            path: path.to_path_buf(),
            source,
        })?;
    parse_ply(path, &bytes)
}

/// Parses 3DGS PLY bytes; `path` is only used in error messages.
pub fn parse_ply(path: &Path, bytes: &[u8]) -> Result<GaussianCloud> {
    let hdr = parse_header(path, bytes)?;
    let be = hdr.big_endian;
    let mut off = hdr.body_start;
    let vi = hdr
        .elements
        .iter()
        .position(|e| e.name == "vertex")
        .ok_or_else(|| perr(path, "no 'element vertex' in the header"))?;
    for el in &hdr.elements[..vi] {
        off = skip_element(path, bytes, off, el, be)?;
    }
    let el = &hdr.elements[vi];
    if let Some(p) = el.props.iter().find(|p| p.list.is_some()) {
        return Err(perr(
            path,
            format!(
                "vertex property '{}' is a list; expected scalar properties only",
                p.name
            ),
        ));
    }
    let mut prop_off = Vec::with_capacity(el.props.len());
    let mut row = 0usize;
    for p in &el.props {
        prop_off.push(row);
        row += p.ty.size();
    }
    let find = |name: &str| -> Result<(usize, Ty)> {
        let i = el
            .props
            .iter()
            .position(|p| p.name == name)
            .ok_or_else(|| perr(path, format!("vertex property '{name}' is missing")))?;
        let ty = el.props[i].ty;
        if ty != Ty::F32 && ty != Ty::F64 {
            return Err(perr(
                path,
                format!("vertex property '{name}' has type {ty:?}, expected float or double"),
            ));
        }
        Ok((prop_off[i], ty))
    };
    let n_rest = el
        .props
        .iter()
        .filter(|p| p.name.starts_with("f_rest_"))
        .count();
    let degree = match n_rest {
        0 => 0,
        9 => 1,
        24 => 2,
        45 => 3,
        m => {
            return Err(perr(
                path,
                format!("{m} f_rest_* properties; expected 0, 9, 24 or 45 (SH degree 0-3)"),
            ))
        }
    };
    let k = ((degree + 1) * (degree + 1)) as usize;
    let mut cols = Vec::new();
    for name in [
        "x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1", "scale_2",
        "rot_0", "rot_1", "rot_2", "rot_3",
    ] {
        cols.push(find(name)?);
    }
    let mut rest = Vec::with_capacity(n_rest);
    for j in 0..n_rest {
        rest.push(find(&format!("f_rest_{j}"))?);
    }
    let n = el.count;
    let need = row
        .checked_mul(n)
        .and_then(|v| v.checked_add(off))
        .ok_or_else(|| perr(path, "vertex count too large"))?;
    if bytes.len() < need {
        return Err(perr(
            path,
            format!(
                "body truncated: {n} vertices of {row} bytes need {} bytes, file has {}",
                need - off,
                bytes.len().saturating_sub(off)
            ),
        ));
    }
    let mut cloud = GaussianCloud::new(degree);
    cloud.means.reserve(n);
    cloud.sh.resize(n * k * 3, 0.0);
    for i in 0..n {
        let r = &bytes[off + i * row..off + (i + 1) * row];
        let v = |c: (usize, Ty)| read_scalar(&r[c.0..], c.1, be) as f32;
        cloud.means.push([v(cols[0]), v(cols[1]), v(cols[2])]);
        let sh = &mut cloud.sh[i * k * 3..(i + 1) * k * 3];
        sh[0] = v(cols[3]);
        sh[1] = v(cols[4]);
        sh[2] = v(cols[5]);
        // f_rest is channel-major: index c * (K-1) + (k-1).
        for (j, &c) in rest.iter().enumerate() {
            let ch = j / (k - 1);
            let kk = j % (k - 1) + 1;
            sh[kk * 3 + ch] = v(c);
        }
        cloud.logit_opacities.push(v(cols[6]));
        cloud.log_scales.push([v(cols[7]), v(cols[8]), v(cols[9])]);
        cloud
            .quats
            .push([v(cols[10]), v(cols[11]), v(cols[12]), v(cols[13])]);
    }
    // A vertex holding any NaN or infinite number is refused, with the count and the first.
    let bad_vertex = |i: usize| {
        cloud.means[i]
            .iter()
            .chain(&cloud.log_scales[i])
            .chain(&cloud.quats[i])
            .chain(std::iter::once(&cloud.logit_opacities[i]))
            .chain(&cloud.sh[i * k * 3..(i + 1) * k * 3])
            .any(|x| !x.is_finite())
    };
    let per_vertex = (0..n).map(|i| if bad_vertex(i) { f32::NAN } else { 0.0 });
    if let Some(nf) = common::files::non_finite(per_vertex) {
        return Err(perr(
            path,
            format!(
                "{} of {n} vertices hold NaN or infinite values (the first: vertex {})",
                nf.count, nf.first
            ),
        ));
    }
    Ok(cloud)
}

/// The PLY bytes of a cloud (binary little endian, float32, INRIA property order).
pub fn ply_bytes(cloud: &GaussianCloud) -> Result<Vec<u8>> {
    cloud.validate()?;
    let k = cloud.sh_k();
    let n_rest = 3 * (k - 1);
    let mut h = String::new();
    h.push_str("ply\nformat binary_little_endian 1.0\n");
    h.push_str(&format!("element vertex {}\n", cloud.len()));
    for p in [
        "x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2",
    ] {
        h.push_str(&format!("property float {p}\n"));
    }
    for j in 0..n_rest {
        h.push_str(&format!("property float f_rest_{j}\n"));
    }
    for p in [
        "opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3",
    ] {
        h.push_str(&format!("property float {p}\n"));
    }
    h.push_str("end_header\n");
    let floats = 17 + n_rest;
    let mut out = Vec::with_capacity(h.len() + cloud.len() * floats * 4);
    out.extend_from_slice(h.as_bytes());
    for i in 0..cloud.len() {
        let sh = &cloud.sh[i * k * 3..(i + 1) * k * 3];
        let mut put = |v: f32| out.extend_from_slice(&v.to_le_bytes());
        cloud.means[i].iter().for_each(|&v| put(v));
        (0..3).for_each(|_| put(0.0));
        (0..3).for_each(|c| put(sh[c]));
        for c in 0..3 {
            for kk in 1..k {
                put(sh[kk * 3 + c]);
            }
        }
        put(cloud.logit_opacities[i]);
        cloud.log_scales[i].iter().for_each(|&v| put(v));
        cloud.quats[i].iter().for_each(|&v| put(v));
    }
    Ok(out)
}

/// Writes a cloud as a 3DGS PLY file atomically (temp file + rename).
pub fn write_ply(path: &Path, cloud: &GaussianCloud) -> Result<()> {
    let bytes = ply_bytes(cloud)?;
    crate::write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_vertices_are_refused_with_the_count_and_the_first() {
        let mut cloud = GaussianCloud::new(0);
        for i in 0..5 {
            cloud.means.push([i as f32, 0.0, 2.0]);
            cloud.sh.extend([0.1, 0.2, 0.3]);
            cloud.logit_opacities.push(0.0);
            cloud.log_scales.push([-4.0; 3]);
            cloud.quats.push([1.0, 0.0, 0.0, 0.0]);
        }
        cloud.means[2][1] = f32::NAN;
        cloud.log_scales[4][0] = f32::INFINITY;
        let bytes = ply_bytes(&cloud).unwrap();
        let e = parse_ply(Path::new("bad.ply"), &bytes)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("2 of 5 vertices") && e.contains("vertex 2"),
            "{e}"
        );
        let e = read_ply(Path::new("/dev/zero")).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
    }
}
