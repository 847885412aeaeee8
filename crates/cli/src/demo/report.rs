//! The demo's `index.html`: plain HTML with relative links to the pictures and animations
//! next to it, the continuity table and the timings.

use std::fmt::Write as _;

/// One timed step of the demo.
pub struct Step {
    /// What ran.
    pub name: String,
    /// Wall-clock seconds.
    pub secs: f64,
}

/// One avatar and what it holds.
pub struct Person {
    /// File stem: `NAME.fwr`, debug pictures in `reconstruct_NAME/` when it has a photo.
    pub name: String,
    /// One line about it.
    pub caption: String,
    /// Its input photo (relative), empty for try-on results.
    pub photo: String,
    /// Body-layer Gaussians.
    pub body: usize,
    /// (category, Gaussians) of each garment layer.
    pub garments: Vec<(String, usize)>,
}

/// One animation: GIF and contact sheet (relative paths).
pub struct Animation {
    /// The GIF.
    pub gif: String,
    /// The contact sheet PNG.
    pub sheet: String,
    /// One line about it.
    pub caption: String,
}

/// Everything the report shows.
pub struct Report {
    /// The user's photo (`--input`), `None` for the built-in subjects.
    pub input: Option<String>,
    /// Reconstructed and swapped avatars.
    pub people: Vec<Person>,
    /// The animations.
    pub animations: Vec<Animation>,
    /// A line about the body-layer renders.
    pub body_note: String,
    /// The evaluation's JSON, its error, or `None` when it was skipped.
    pub eval: Option<Result<serde_json::Value, String>>,
    /// The evaluation's settings, in words.
    pub eval_settings: String,
    /// Timings.
    pub steps: Vec<Step>,
    /// Total seconds.
    pub total: f64,
}

/// Escapes text for HTML.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The continuity variants in table order, with what each row means.
const ROWS: [(&str, &str); 5] = [
    (
        "baseline",
        "One monolithic layer (body and garment together) skinned by nearest body vertex, with \
         no seam closing and no composition: how an avatar made by a body-only method (LHM-style) \
         moves. A skirt's Gaussians follow the leg they are nearest to, so under a kick the skirt \
         tears open between the legs; every other row is compared with this split fraction.",
    ),
    (
        "no_seam_closing",
        "The full method without seam closing (Eq. 6-7): the garment is its own layer with \
         re-queried skinning and composition, but inner-thigh garment Gaussians stay where the \
         photo put them instead of being moved toward the canonical mid-plane between the legs.",
    ),
    (
        "no_skin_requery",
        "The full method without the skinning re-query (Eq. 9): seam closing and composition run, \
         but each garment Gaussian keeps nearest-vertex weights instead of weights averaged from \
         the diffused skinning field over 13 samples of its extent, so it is still tied to one leg.",
    ),
    (
        "no_composition",
        "The full method without the garment-body composition: the continuity initialisation \
         runs, but body Gaussians at the garment junction (waist, hem) neither take on the \
         garment's per-frame displacement nor have their skinning blended toward the garment's, \
         so gaps can open where garment and body meet.",
    ),
    (
        "full",
        "The full method: separate garment layer, seam closing, skinning re-query from the \
         diffused field and composition. Lower split fraction than the baseline means the skirt \
         stays closed; higher garment PSNR/SSIM means the animated garment matches the simulated \
         ground-truth cloth better.",
    ),
];

fn table_html(v: &serde_json::Value, s: &mut String) {
    let all = v.get("all").unwrap_or(v);
    let num = |row: &serde_json::Value, k: &str| row.get(k).and_then(|x| x.as_f64());
    let base = all.get("baseline").and_then(|r| num(r, "split_fraction"));
    s.push_str(
        "<table>\n<tr><th>variant</th><th>split fraction</th><th>vs baseline</th>\
         <th>garment PSNR (dB)</th><th>garment SSIM</th><th>frames</th></tr>\n",
    );
    for (name, _) in ROWS {
        let Some(row) = all.get(name) else { continue };
        let f = |k: &str, p: usize| num(row, k).map_or("-".into(), |x| format!("{x:.p$}"));
        let vs = match (num(row, "split_fraction"), base) {
            (Some(x), Some(b)) if b > 0.0 => format!("{:+.1} %", 100.0 * (x - b) / b),
            _ => "-".into(),
        };
        let _ = writeln!(
            s,
            "<tr><td>{name}</td><td>{}</td><td>{vs}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            f("split_fraction", 4),
            f("garment_psnr", 2),
            f("garment_ssim", 4),
            f("frames", 0),
        );
    }
    s.push_str("</table>\n<p>What each row is:</p>\n<dl>\n");
    for (name, text) in ROWS {
        let _ = writeln!(s, "<dt><code>{name}</code></dt><dd>{text}</dd>");
    }
    s.push_str(
        "</dl>\n<p>Split fraction: background pixels inside the true garment silhouette below \
         the crotch and between the projected leg centrelines, over those silhouette pixels \
         (0 = the skirt never splits). PSNR and SSIM are measured over the true garment \
         silhouette against the simulated cloth, from the subject's cameras.</p>\n",
    );
}

fn img(s: &mut String, src: &str, alt: &str, width: u32) {
    let _ = write!(
        s,
        "<a href=\"{0}\"><img src=\"{0}\" alt=\"{1}\" width=\"{width}\"></a>",
        esc(src),
        esc(alt)
    );
}

/// The report as HTML.
pub fn html(r: &Report) -> String {
    let mut s = String::new();
    s.push_str(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>forwardrobe demo</title>\n\
         <style>body{font-family:sans-serif;max-width:1200px;margin:1em auto;padding:0 1em}\
         table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;\
         padding:3px 8px;text-align:left}figure{display:inline-block;margin:0.5em;\
         vertical-align:top}figcaption{max-width:420px;font-size:90%}dd{margin-bottom:0.6em}\
         </style></head><body>\n<h1>forwardrobe demo</h1>\n",
    );
    let _ = writeln!(
        s,
        "<p>Input: {}. Each photo was reconstructed into a garment-aware Gaussian avatar (body \
         layer + garment asset), animated, its garment recoloured and swapped onto the other \
         person. Total {:.1} s.</p>",
        match &r.input {
            Some(p) => format!(
                "the user's photo <code>{}</code>, plus the built-in synthetic subject in \
                 trousers as the try-on garment source",
                esc(p)
            ),
            None => "two built-in synthetic people from the synthetic generator (one in a \
                     skirt, one in trousers), each seen only through its single front photo"
                .into(),
        },
        r.total
    );

    s.push_str("<h2>Inputs and garment labels</h2>\n");
    for p in r.people.iter().filter(|p| !p.photo.is_empty()) {
        let d = format!("reconstruct_{}", p.name);
        let _ = writeln!(s, "<h3>{} — {}</h3>\n<div>", esc(&p.name), esc(&p.caption));
        for (src, what) in [
            (p.photo.clone(), "input photo"),
            (
                format!("{d}/labels_input_view.png"),
                "garment labels, input view",
            ),
            (
                format!("{d}/layers_body_garment_input_view.png"),
                "body / garment layers, input view",
            ),
            (
                format!("{d}/labels_canonical_front_back.png"),
                "labels, canonical front and back",
            ),
            (format!("{d}/rerender_vs_photo.png"), "re-render vs photo"),
        ] {
            s.push_str("<figure>");
            img(&mut s, &src, what, 256);
            let _ = write!(s, "<figcaption>{}</figcaption></figure>", esc(what));
        }
        s.push_str("</div>\n");
    }
    s.push_str(
        "<h2>Avatars</h2>\n<table>\n<tr><th>avatar</th><th>what</th><th>body Gaussians</th>\
         <th>garment layers (category: Gaussians)</th></tr>\n",
    );
    for p in &r.people {
        let g: Vec<String> = p
            .garments
            .iter()
            .map(|(c, n)| format!("{}: {n}", esc(c)))
            .collect();
        let _ = writeln!(
            s,
            "<tr><td><a href=\"{0}.fwr\">{0}.fwr</a></td><td>{1}</td><td>{2}</td><td>{3}</td></tr>",
            esc(&p.name),
            esc(&p.caption),
            p.body,
            g.join(", ")
        );
    }
    s.push_str("</table>\n<h2>Animations</h2>\n");
    for a in &r.animations {
        s.push_str("<div><figure>");
        img(&mut s, &a.gif, &a.caption, 320);
        let _ = write!(
            s,
            "<figcaption>{} <a href=\"{}\">GIF</a></figcaption></figure><figure>",
            esc(&a.caption),
            esc(&a.gif)
        );
        img(&mut s, &a.sheet, "contact sheet", 640);
        let _ = writeln!(
            s,
            "<figcaption>Contact sheet: <a href=\"{}\">{}</a></figcaption></figure></div>",
            esc(&a.sheet),
            esc(&a.sheet)
        );
    }

    s.push_str("<h2>Continuity evaluation</h2>\n");
    let _ = writeln!(
        s,
        "<p>On synthetic subjects with simulated ground-truth cloth ({}){}; raw rows in \
         <a href=\"continuity.json\">continuity.json</a>, progress in \
         <a href=\"continuity_log.txt\">continuity_log.txt</a>.</p>",
        esc(&r.eval_settings),
        if r.input.is_some() {
            ", not on the user's photo: it needs true frames of the moving garment, which one \
             photo does not have"
        } else {
            ""
        }
    );
    match &r.eval {
        None => s.push_str("<p>Skipped (<code>--eval-subjects 0</code>).</p>\n"),
        Some(Err(e)) => {
            let _ = writeln!(s, "<p><b>The evaluation failed:</b> {}</p>", esc(e));
        }
        Some(Ok(v)) => table_html(v, &mut s),
    }

    s.push_str("<h2>Body layer</h2>\n");
    let _ = writeln!(
        s,
        "<p>The built-in body as Gaussians coloured by skinning region (left side lighter), \
         driven by procedural motions: {}.</p>\n<div>",
        esc(&r.body_note)
    );
    for f in [
        "body_rest_regions.png",
        "walk_000.png",
        "walk_008.png",
        "walk_016.png",
        "walk_024.png",
        "kick_030.png",
        "wave_015.png",
    ] {
        s.push_str("<figure>");
        img(&mut s, f, f, 160);
        let _ = write!(s, "<figcaption>{f}</figcaption></figure>");
    }
    s.push_str(
        "</div>\n<p>Posed meshes: <a href=\"walk_016.obj\">walk_016.obj</a>, \
         <a href=\"kick_030.obj\">kick_030.obj</a>.</p>\n",
    );

    s.push_str("<h2>Timings</h2>\n<table>\n<tr><th>step</th><th>seconds</th></tr>\n");
    for st in &r.steps {
        let _ = writeln!(
            s,
            "<tr><td>{}</td><td>{:.1}</td></tr>",
            esc(&st.name),
            st.secs
        );
    }
    let _ = writeln!(
        s,
        "<tr><th>total (wall clock)</th><th>{:.1}</th></tr>\n</table>\n</body></html>",
        r.total
    );
    s
}
