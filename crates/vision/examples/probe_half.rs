use vision::landmarks::{model::infer, roi::Roi, sample::crop_input};
fn main() {
    for p in std::env::args().skip(1) {
        let img = image::open(&p).unwrap().to_rgb8();
        let (w, h) = (img.width(), img.height());
        for (name, roi) in [
            ("letterbox", Roi::letterbox(w, h)),
            ("half", Roi::half_body(w, h)),
        ] {
            let out = infer(&crop_input(&img, &roi)).unwrap();
            let y = |k: usize| roi.crop_to_image(out.landmarks[k][0], out.landmarks[k][1])[1];
            // second pass from aux
            let c = roi.crop_to_image(out.landmarks[33][0], out.landmarks[33][1]);
            let s = roi.crop_to_image(out.landmarks[34][0], out.landmarks[34][1]);
            let r2 = Roi::from_aux(c, s, 1.25);
            let o2 = infer(&crop_input(&img, &r2)).unwrap();
            let y2 = |k: usize| r2.crop_to_image(o2.landmarks[k][0], o2.landmarks[k][1])[1];
            println!("{p} {name}: pres {:.2} sh {:.0} hip {:.0} knee {:.0} | 2nd pres {:.2} sh {:.0} hip {:.0} knee {:.0}", out.presence,
                (y(11)+y(12))/2.0, (y(23)+y(24))/2.0, (y(25)+y(26))/2.0, o2.presence, (y2(11)+y2(12))/2.0, (y2(23)+y2(24))/2.0, (y2(25)+y2(26))/2.0);
        }
    }
}
