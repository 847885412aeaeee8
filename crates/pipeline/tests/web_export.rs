//! The skinning renderer's data (the browser viewer's bundle, the glb) reproduces the CPU
//! frame: the canonical state of a frame skinned by that frame's joint matrices is the rig's
//! posed frame, the motion file holds exactly what its header says, and the glb's joint nodes,
//! inverse bind matrices and animation skin the canonical Gaussians like the rig's LBS.

use body::joints::{JOINT_PARENTS, NUM_JOINTS};
use glam::{Mat4, Quat, Vec3, Vec4};
use pipeline::animate::{with_rig, DriveOptions};
use pipeline::export::{export_bytes, ExportFormat, ExportOptions};
use pipeline::gltf::{parse_glb, SplatNames};
use pipeline::web::{WebAvatar, WebMotion, INFLUENCES, STATE_FLOATS};
use pipeline::Models;

fn apply(b: &[f32; 12], p: [f32; 3]) -> [f32; 3] {
    std::array::from_fn(|r| {
        b[r * 4] * p[0] + b[r * 4 + 1] * p[1] + b[r * 4 + 2] * p[2] + b[r * 4 + 3]
    })
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f32>().sqrt()
}

#[test]
fn canonical_state_skinned_by_the_frames_bones_is_the_cpu_frame() {
    let models = Models::load().unwrap();
    let av = avatar::animate::fixture::skirt_avatar(models.body, 3000, true).unwrap();
    let drive = DriveOptions::new("kick");
    with_rig(&models, &av, &drive, |rig| {
        assert!(rig.has_dynamics());
        let web = WebAvatar::from_rig(rig, &av).unwrap();
        assert_eq!(web.len(), rig.anim.len());
        let motion = WebMotion::from_rig(rig, &web, "kick", 24).unwrap();
        assert_eq!(motion.frames, 24);
        // The module moves every garment Gaussian; nothing moves without a reason.
        let garment = &web.layers[1];
        assert_eq!(motion.moved[1].len(), garment.cloud.len());
        assert!(motion.moved[0].len() < web.layers[0].cloud.len() / 2);
        let skin = rig.anim.skin();
        for k in [0usize, 11, 23] {
            let canon = rig.canonical_frame(k).unwrap();
            let posed = rig.frame(k).unwrap();
            let bones = &motion.bones[k * NUM_JOINTS..(k + 1) * NUM_JOINTS];
            let mut worst = 0.0f32;
            for i in 0..canon.len() {
                let (a, b) = (skin.offsets[i] as usize, skin.offsets[i + 1] as usize);
                let mut p = [0.0f32; 3];
                for e in a..b {
                    let q = apply(&bones[skin.joints[e] as usize], canon.means[i]);
                    for c in 0..3 {
                        p[c] += skin.weights[e] * q[c];
                    }
                }
                worst = worst.max(dist(p, posed.means[i]));
            }
            // Float32 LBS of the same numbers in another order: well under a micrometre.
            assert!(
                worst < 1e-5,
                "frame {k}: skinned canonical state is {worst} m off"
            );
            // The motion's states of the garment are the canonical frame's.
            let per_frame: usize = motion.moved.iter().map(Vec::len).sum::<usize>() * STATE_FLOATS;
            let s = &motion.states[k * per_frame..];
            let skip = motion.moved[0].len() * STATE_FLOATS;
            let i0 = garment.range.start + motion.moved[1][0] as usize;
            assert_eq!(&s[skip..skip + 3], &canon.means[i0][..]);
        }
        // The file holds what its header says.
        let bytes = motion.to_bytes();
        assert_eq!(&bytes[..4], b"FWM1");
        let moved: usize = motion.moved.iter().map(Vec::len).sum();
        let states = moved * STATE_FLOATS;
        let frame_bytes = NUM_JOINTS * 48 + states * 2 + (states % 2) * 2;
        assert_eq!(bytes.len(), 20 + 4 * (2 + moved) + 24 * frame_bytes);
        // Top-4 weights: renormalised, and the skinning bytes sum to 255 per Gaussian.
        for l in &web.layers {
            for w in &l.weights {
                assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5);
            }
        }
        let sb = web.skin_bytes(1);
        assert_eq!(sb.len(), garment.cloud.len() * INFLUENCES * 2);
        for row in sb.chunks(8) {
            let sum: u32 = row.chunks(2).map(|v| (v[0]) as u32).sum();
            assert_eq!(sum, 255);
        }
        Ok(())
    })
    .unwrap();
}

fn accessor_floats(doc: &serde_json::Value, bin: &[u8], index: usize) -> Vec<f32> {
    let a = &doc["accessors"][index];
    assert_eq!(a["componentType"], 5126);
    let v = &doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let (o, n) = (
        v["byteOffset"].as_u64().unwrap() as usize,
        v["byteLength"].as_u64().unwrap() as usize,
    );
    bin[o..o + n]
        .chunks(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fn accessor_bytes(doc: &serde_json::Value, bin: &[u8], index: usize) -> Vec<u8> {
    let a = &doc["accessors"][index];
    let v = &doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let (o, n) = (
        v["byteOffset"].as_u64().unwrap() as usize,
        v["byteLength"].as_u64().unwrap() as usize,
    );
    bin[o..o + n].to_vec()
}

#[test]
fn glb_skeleton_and_animation_skin_like_the_rig() {
    let models = Models::load().unwrap();
    let av = avatar::animate::fixture::skirt_avatar(models.body, 3000, true).unwrap();
    let mut drive = DriveOptions::new("walk");
    drive.dynamics = pipeline::animate::DynamicsChoice::Off;
    let glb = export_bytes(
        &models,
        &av,
        &ExportOptions {
            format: ExportFormat::Glb,
            drive: Some(drive.clone()),
            frame: None,
            gltf_names: SplatNames::Draft,
        },
    )
    .unwrap();
    let (doc, bin) = parse_glb(&glb).unwrap();
    assert_eq!(
        doc["skins"][0]["joints"].as_array().unwrap().len(),
        NUM_JOINTS
    );
    let anim = &doc["animations"][0];
    assert_eq!(anim["channels"].as_array().unwrap().len(), NUM_JOINTS + 1);
    let prim = &doc["meshes"][1]["primitives"][0];
    assert_eq!(prim["mode"], 0);
    assert!(prim["extensions"]["KHR_gaussian_splatting"].is_object());
    for a in [
        "POSITION",
        "COLOR_0",
        "_ROTATION",
        "_SCALE",
        "_OPACITY",
        "JOINTS_0",
        "WEIGHTS_0",
    ] {
        assert!(prim["attributes"][a].is_u64(), "no {a}");
    }
    let attr = |name: &str| prim["attributes"][name].as_u64().unwrap() as usize;
    let pos = accessor_floats(&doc, &bin, attr("POSITION"));
    let joints = accessor_bytes(&doc, &bin, attr("JOINTS_0"));
    let weights = accessor_floats(&doc, &bin, attr("WEIGHTS_0"));
    let ibm = accessor_floats(
        &doc,
        &bin,
        doc["skins"][0]["inverseBindMatrices"].as_u64().unwrap() as usize,
    );
    // Joint node globals at key k: rest offsets and the animated rotations (and root move).
    let node = |j: usize| &doc["nodes"][j];
    let key_of = |path: &str, j: usize| -> Vec<f32> {
        let ch = anim["channels"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["target"]["node"] == j && c["target"]["path"] == path)
            .unwrap();
        let s = &anim["samplers"][ch["sampler"].as_u64().unwrap() as usize];
        accessor_floats(&doc, &bin, s["output"].as_u64().unwrap() as usize)
    };
    with_rig(&models, &av, &drive, |rig| {
        let web = WebAvatar::from_rig(rig, &av).unwrap();
        let motion = WebMotion::from_rig(rig, &web, "walk", 40).unwrap();
        let layer = &web.layers[1];
        for k in [0usize, 9, 20] {
            let mut global = vec![Mat4::IDENTITY; NUM_JOINTS];
            for j in 0..NUM_JOINTS {
                let r = key_of("rotation", j);
                let q = Quat::from_xyzw(r[k * 4], r[k * 4 + 1], r[k * 4 + 2], r[k * 4 + 3]);
                let t = if j == 0 {
                    let t = key_of("translation", 0);
                    Vec3::new(t[k * 3], t[k * 3 + 1], t[k * 3 + 2])
                } else {
                    let t = node(j)["translation"].as_array().unwrap();
                    Vec3::new(
                        t[0].as_f64().unwrap() as f32,
                        t[1].as_f64().unwrap() as f32,
                        t[2].as_f64().unwrap() as f32,
                    )
                };
                let local = Mat4::from_rotation_translation(q, t);
                let p = JOINT_PARENTS[j];
                global[j] = if p < 0 {
                    local
                } else {
                    global[p as usize] * local
                };
            }
            let skin: Vec<Mat4> = (0..NUM_JOINTS)
                .map(|j| global[j] * Mat4::from_cols_slice(&ibm[j * 16..j * 16 + 16]))
                .collect();
            let bones = &motion.bones[k * NUM_JOINTS..(k + 1) * NUM_JOINTS];
            let mut worst = 0.0f32;
            for i in 0..layer.cloud.len() {
                let p = Vec4::new(pos[i * 3], pos[i * 3 + 1], pos[i * 3 + 2], 1.0);
                let mut g = Vec4::ZERO;
                let mut r = [0.0f32; 3];
                for s in 0..INFLUENCES {
                    let (j, w) = (joints[i * 4 + s] as usize, weights[i * 4 + s]);
                    g += w * (skin[j] * p);
                    let q = apply(&bones[j], layer.cloud.means[i]);
                    for c in 0..3 {
                        r[c] += w * q[c];
                    }
                }
                worst = worst.max(dist([g.x, g.y, g.z], r));
            }
            // Two float32 routes through a chain of up to 20 joints: tens of micrometres.
            assert!(
                worst < 2e-4,
                "key {k}: the glb's skinning is {worst} m from the rig's"
            );
        }
        Ok(())
    })
    .unwrap();
}
