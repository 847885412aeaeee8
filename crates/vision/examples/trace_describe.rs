//! Prints what the garment rules measured on each photo given (for tuning the rules, not a
//! test): `cargo run --release -p vision --example trace_describe -- PHOTO...`. Writes the
//! working-resolution segmentation next to `$TRACE_OUT` (default `/tmp/trace_describe`).

use std::path::{Path, PathBuf};

use vision::analyse::{analyse_photo, AnalyseOptions};
use vision::describe::heuristic::{
    hem_position, leg_hems, waist_band, width_step_hem, without_feet,
};
use vision::describe::HeuristicDescriber;
use vision::segment::working::WorkingFrame;
use vision::segment::SegLabel;

fn main() {
    let out: PathBuf = std::env::var_os("TRACE_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|| "/tmp/trace_describe".into());
    std::fs::create_dir_all(&out).expect("out dir");
    let model = body::builtin::builtin().expect("model");
    let rules = HeuristicDescriber::default();
    for arg in std::env::args().skip(1) {
        let path = Path::new(&arg);
        let a = match analyse_photo(model, path, &AnalyseOptions::default(), &rules, &|_| {}) {
            Ok(a) => a,
            Err(e) => {
                println!("{arg}: {e}");
                continue;
            }
        };
        let full = a.full_parts();
        let seg = &a.segmentation;
        let fg: Vec<bool> = seg
            .labels
            .iter()
            .map(|&l| l != SegLabel::Background)
            .collect();
        let (rgb, seg, parts) =
            match WorkingFrame::from_mask(&fg, seg.width, seg.height, rules.working_long_side) {
                Some(f) => (
                    f.shrink_rgb(&a.photo),
                    f.shrink_labels(seg),
                    f.shrink_parts(&full),
                ),
                None => (a.photo.clone(), seg.clone(), full),
            };
        let seg = without_feet(&seg, &parts);
        let ev = rules.bridge_evidence(&seg, &parts);
        let n = |l| seg.count(l);
        println!(
            "{arg}: {} | cut {} | from {:?} | upper {} lower {} skin {} | bridge {}/{} off {:.2} split {:?} \
             skirt_like {} | hem {:?} leg hems {:?} | shorts_hem {:?} width_step {:?} | dress {} \
             one_piece {} shaded {} gap {:.2} waist {:?}",
            a.garment_summary(),
            vision::frame_cut::hem_cut_by_frame(&seg),
            a.labels_from,
            n(SegLabel::Upper),
            n(SegLabel::Lower),
            n(SegLabel::Skin),
            ev.bridged_rows,
            ev.informative_rows,
            ev.off_body_fraction,
            ev.hem_split_fraction,
            ev.skirt_like,
            hem_position(&seg, &parts),
            leg_hems(&seg, &parts),
            rules.shorts_hem(&rgb, &seg, &parts),
            width_step_hem(&seg, &parts),
            rules.is_dress(&rgb, &seg, &parts),
            rules.is_one_piece(&rgb, &seg, &parts),
            rules.same_fabric_shaded(&rgb, &seg),
            rules.model_gap(&rgb, &seg),
            waist_band(&rgb, &seg, &parts),
        );
        if std::env::var_os("TRACE_WIDTHS").is_some() {
            print_leg_widths(&seg, &parts);
        }
        for w in &a.warnings {
            println!("  warning: {w}");
        }
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("photo");
        let mut overlay = rgb.clone();
        let lab = seg.to_rgb_image();
        for (p, q) in overlay.pixels_mut().zip(lab.pixels()) {
            if q.0 != [0, 0, 0] {
                for c in 0..3 {
                    p.0[c] = ((p.0[c] as u16 + q.0[c] as u16) / 2) as u8;
                }
            }
        }
        overlay.save(out.join(format!("{stem}.png"))).expect("png");
    }
}

/// Per row from the crotch to the ankles: the leg position and the lower garment's width left
/// and right of the hips' midline.
fn print_leg_widths(seg: &vision::segment::Segmentation, parts: &vision::parts::PartMap) {
    let j = |n: &str| {
        body::joints::joint_index(n)
            .and_then(|i| parts.joints_2d.get(i))
            .map(|p| p[0])
    };
    let (Some(l), Some(r)) = (j("left_hip"), j("right_hip")) else {
        return;
    };
    let mid = ((0.5 * (l + r)).max(0.0) as usize).min(seg.width);
    let w = seg.width;
    let (y0, y1) = (
        parts.crotch_y.max(0.0) as usize,
        (parts.ankle_y as usize).min(seg.height),
    );
    for y in y0..y1 {
        let row = &seg.labels[y * w..(y + 1) * w];
        let n = |xs: &[vision::segment::SegLabel]| {
            xs.iter()
                .filter(|&&k| k == vision::segment::SegLabel::Lower)
                .count()
        };
        print!(
            "{:.2}:{}/{} ",
            vision::describe::heuristic::leg_position(parts, y as f32 + 0.5),
            n(&row[..mid]),
            n(&row[mid..])
        );
    }
    println!();
}
