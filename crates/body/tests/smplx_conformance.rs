//! The SMPL-X loader against the smplx package (0.1.28) on a synthetic model in
//! the SMPL-X `.npz` layout: all 6 parameter sets, vertices and 55 joints.
//!
//! Precision: the model is stored and skinned in f32; FK runs in f64. The
//! reference is float64. Vertices are O(1) m, and each output is a sum of
//! ~500 blend terms and 55-term LBS blends, so f32 rounding (2^-24 relative
//! per operation, errors partly cancelling) stays well below the 1e-5 bound.

use body::smplx::load_smplx;
use body::{Pose, ShapeParams};
use npyz::npz::NpzArchive;
use npyz::WriterBuilder;
use std::path::PathBuf;

type Writer = npyz::npz::NpzWriter<std::fs::File>;

fn write_array<T: npyz::AutoSerialize>(zip: &mut Writer, name: &str, shape: &[u64], data: Vec<T>) {
    let mut w = zip
        .array::<T>(name, Default::default())
        .unwrap()
        .default_dtype()
        .shape(shape)
        .begin_nd()
        .unwrap();
    w.extend(data).unwrap();
    w.finish().unwrap();
}

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/smplx")
        .join(name)
}

fn read(npz: &mut NpzArchive<std::io::BufReader<std::fs::File>>, key: &str) -> Vec<f64> {
    npz.by_name(key)
        .unwrap()
        .unwrap()
        .into_vec::<f64>()
        .unwrap()
}

#[test]
fn matches_smplx_package_on_all_parameter_sets() {
    let model = load_smplx(&fixture("SMPLX_SYNTHETIC.npz")).unwrap();
    assert_eq!(model.num_vertices(), 1500);
    let mut out = NpzArchive::open(fixture("smplx_outputs.npz")).unwrap();
    let betas = read(&mut out, "betas");
    let expr = read(&mut out, "expression");
    let full_pose = read(&mut out, "full_pose");
    let transl = read(&mut out, "transl");
    let verts = read(&mut out, "vertices");
    let joints = read(&mut out, "joints55");
    let mut worst_v = 0.0f64;
    let mut worst_j = 0.0f64;
    for b in 0..6 {
        let shape = ShapeParams::Betas {
            betas: betas[b * 10..b * 10 + 10]
                .iter()
                .map(|&x| x as f32)
                .collect(),
            expression: expr[b * 10..b * 10 + 10]
                .iter()
                .map(|&x| x as f32)
                .collect(),
        };
        let fp: Vec<f32> = full_pose[b * 165..(b + 1) * 165]
            .iter()
            .map(|&x| x as f32)
            .collect();
        let t = [
            transl[b * 3] as f32,
            transl[b * 3 + 1] as f32,
            transl[b * 3 + 2] as f32,
        ];
        let pose = Pose::from_full_pose(&fp, t).unwrap();
        let posed = model.forward(&shape, &pose).unwrap();
        for (i, v) in posed.vertices.iter().enumerate() {
            for c in 0..3 {
                let e = (v[c] as f64 - verts[(b * 1500 + i) * 3 + c]).abs();
                worst_v = worst_v.max(e);
            }
        }
        for (i, j) in posed.joints.iter().enumerate() {
            for c in 0..3 {
                let e = (j[c] as f64 - joints[(b * 55 + i) * 3 + c]).abs();
                worst_j = worst_j.max(e);
            }
        }
    }
    println!("max vertex error {worst_v:.3e} m, max joint error {worst_j:.3e} m");
    assert!(worst_v <= 1e-5, "vertex error {worst_v}");
    assert!(worst_j <= 1e-5, "joint error {worst_j}");
}

#[test]
fn float32_and_float64_files_load_the_same() {
    // Write a float32 copy of the model and check it loads to the same values.
    let src = fixture("SMPLX_SYNTHETIC.npz");
    let m64 = load_smplx(&src).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let dst = dir.path().join("SMPLX_F32.npz");
    let mut input = NpzArchive::open(&src).unwrap();
    let names: Vec<String> = input.array_names().map(str::to_string).collect();
    let file = std::fs::File::create(&dst).unwrap();
    let mut zip = npyz::npz::NpzWriter::new(file);
    for name in names {
        let arr = input.by_name(&name).unwrap().unwrap();
        let shape = arr.shape().to_vec();
        let descr = match arr.dtype() {
            npyz::DType::Plain(ts) => ts.to_string(),
            _ => unreachable!(),
        };
        if descr == "<f8" {
            let data: Vec<f32> = arr
                .into_vec::<f64>()
                .unwrap()
                .into_iter()
                .map(|x| x as f32)
                .collect();
            write_array(&mut zip, &name, &shape, data);
        } else if descr == "<f4" {
            let data = arr.into_vec::<f32>().unwrap();
            write_array(&mut zip, &name, &shape, data);
        } else {
            let data = arr.into_vec::<i64>().unwrap();
            write_array(&mut zip, &name, &shape, data);
        }
    }
    drop(zip);
    let m32 = load_smplx(&dst).unwrap();
    // The f64 file is rounded to f32 on load, so both hold the same f32 values.
    assert_eq!(m32.template, m64.template);
    assert_eq!(m32.skin, m64.skin);
}

#[test]
fn bad_files_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    // Missing file.
    let e = load_smplx(&dir.path().join("nope.npz"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("nope.npz"), "{e}");
    // Not a zip / truncated.
    let bytes = std::fs::read(fixture("SMPLX_SYNTHETIC.npz")).unwrap();
    let trunc = dir.path().join("trunc.npz");
    std::fs::write(&trunc, &bytes[..bytes.len() / 2]).unwrap();
    let e = load_smplx(&trunc).unwrap_err().to_string();
    assert!(e.contains("trunc.npz"), "{e}");
    // Wrong shape: a file whose v_template is [10, 2].
    let bad = dir.path().join("bad.npz");
    {
        let file = std::fs::File::create(&bad).unwrap();
        let mut zip = npyz::npz::NpzWriter::new(file);
        write_array(&mut zip, "v_template", &[10, 2], vec![0.0f64; 20]);
    }
    let e = load_smplx(&bad).unwrap_err().to_string();
    assert!(
        e.contains("bad.npz") && e.contains("v_template") && e.contains("[N, 3]"),
        "{e}"
    );
}
