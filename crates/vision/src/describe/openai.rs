//! Garment description by any OpenAI-compatible chat endpoint with image input (vLLM,
//! llama.cpp server, Ollama, ...): POST `{endpoint}/v1/chat/completions` with the garment crop
//! as a base64 PNG data URL and a prompt asking for strict JSON; the reply is parsed (code
//! fences tolerated), schema-checked and retried on malformed replies and 5xx statuses.
//! Uses the small `http://`-only client in [`super::http`].

use std::time::Duration;

use super::http::{base64, post_json, HttpUrl};
use super::{GarmentDescriber, GarmentDescription, CATEGORIES, LENGTHS, TEXTURES};
use crate::error::VisionError;
use crate::parts::PartMap;
use crate::segment::Segmentation;

/// An OpenAI-compatible VLM client.
#[derive(Clone, Debug, PartialEq)]
pub struct OpenAiDescriber {
    /// Base URL, e.g. `http://localhost:8000` (the client appends `/v1/chat/completions`).
    pub endpoint: String,
    /// Model name sent in the request.
    pub model: String,
    /// Bearer token, if the server wants one.
    pub api_key: Option<String>,
    /// Connect / read / write timeout per attempt.
    pub timeout: Duration,
    /// Extra attempts after a malformed reply or a 5xx status.
    pub retries: usize,
    /// The crop sent is scaled down to at most this many pixels on its longer side.
    pub max_side: u32,
}

impl OpenAiDescriber {
    /// A client with a 30 s timeout per attempt, 2 retries and 512-pixel crops.
    pub fn new(endpoint: &str, model: &str) -> OpenAiDescriber {
        OpenAiDescriber {
            endpoint: endpoint.trim_end_matches('/').to_string(),
            model: model.to_string(),
            api_key: None,
            timeout: Duration::from_secs(30),
            retries: 2,
            max_side: 512,
        }
    }

    /// The instruction sent with the image.
    pub fn prompt() -> String {
        format!(
            "Describe the main garment of the person in this image (the lower garment or dress if there is one, else the top). \
Reply with STRICT JSON only, no prose, exactly these fields: \
{{\"category\": one of {CATEGORIES:?}, \"skirt_like\": true if the garment is one piece spanning the space between the legs (skirts, dresses) else false, \
\"colour\": a common colour name such as \"navy blue\", \"colour_rgb\": [r, g, b] integers 0-255, \
\"texture\": one of {TEXTURES:?}, \"material\": the fabric if clearly visible (e.g. \"denim\", \"knit\"), else \"unknown\", \
\"length\": one of {LENGTHS:?} or null for tops}}"
        )
    }

    /// Describes an image (already cropped to the garment).
    pub fn describe_image(
        &self,
        crop: &image::RgbImage,
    ) -> Result<GarmentDescription, VisionError> {
        let fail = |message: String| VisionError::Endpoint {
            endpoint: self.endpoint.clone(),
            message,
        };
        let url = HttpUrl::parse(&self.endpoint).map_err(&fail)?;
        let crop = shrink(crop, self.max_side);
        let mut png = std::io::Cursor::new(Vec::new());
        crop.write_to(&mut png, image::ImageFormat::Png)
            .map_err(|e| fail(format!("encoding the crop: {e}")))?;
        let data_url = format!("data:image/png;base64,{}", base64(png.get_ref()));
        let request = serde_json::json!({
            "model": self.model,
            "temperature": 0,
            "messages": [{
                "role": "user",
                "content": [
                    {"type": "text", "text": Self::prompt()},
                    {"type": "image_url", "image_url": {"url": data_url}}
                ]
            }]
        });
        let body = serde_json::to_vec(&request).map_err(|e| fail(e.to_string()))?;
        let mut headers = Vec::new();
        if let Some(k) = &self.api_key {
            headers.push(("Authorization", format!("Bearer {k}")));
        }
        let source = format!("openai:{}@{}", self.model, self.endpoint);
        let mut problems = Vec::new();
        for attempt in 0..=self.retries {
            if attempt > 0 {
                std::thread::sleep(Duration::from_millis(100 * attempt as u64));
            }
            let resp = post_json(&url, "/v1/chat/completions", &headers, &body, self.timeout)
                .map_err(|e| fail(format!("request failed: {e}")))?;
            if resp.status >= 500 {
                problems.push(format!("HTTP {}", resp.status));
                continue;
            }
            if resp.status != 200 {
                return Err(fail(format!(
                    "HTTP {}: {}",
                    resp.status,
                    excerpt(&String::from_utf8_lossy(&resp.body))
                )));
            }
            match parse_reply(&resp.body, &source) {
                Ok(d) => return Ok(d),
                Err(e) => problems.push(e),
            }
        }
        Err(fail(format!(
            "no valid reply after {} attempt(s): {}",
            self.retries + 1,
            problems.join("; ")
        )))
    }
}

impl GarmentDescriber for OpenAiDescriber {
    fn describe(
        &self,
        rgb: &image::RgbImage,
        seg: &Segmentation,
        _parts: &PartMap,
    ) -> Result<GarmentDescription, VisionError> {
        self.describe_image(&garment_crop(rgb, seg))
    }
}

/// Parses a chat-completions response body into a description.
pub fn parse_reply(body: &[u8], source: &str) -> Result<GarmentDescription, String> {
    let v: serde_json::Value =
        serde_json::from_slice(body).map_err(|e| format!("response is not JSON: {e}"))?;
    let content = &v["choices"][0]["message"]["content"];
    let text = match content {
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Array(parts) => parts
            .iter()
            .filter_map(|p| p["text"].as_str())
            .collect::<Vec<_>>()
            .join(""),
        _ => return Err("response has no choices[0].message.content".into()),
    };
    let json = extract_json(&text)
        .ok_or_else(|| format!("reply holds no JSON object: {}", excerpt(&text)))?;
    let d: serde_json::Value = serde_json::from_str(json)
        .map_err(|e| format!("reply JSON is malformed ({e}): {}", excerpt(json)))?;
    GarmentDescription::from_json_value(&d, source).map_err(|e| format!("reply JSON: {e}"))
}

/// The JSON object in a reply: code fences and surrounding prose are dropped.
fn extract_json(text: &str) -> Option<&str> {
    let (a, b) = (text.find('{')?, text.rfind('}')?);
    (a < b).then(|| &text[a..=b])
}

fn excerpt(s: &str) -> String {
    let s = s.trim();
    if s.chars().count() > 200 {
        format!("{}...", s.chars().take(200).collect::<String>())
    } else {
        s.to_string()
    }
}

/// The garment's bounding box (10 % margin) cut from the image; the whole image when the
/// segmentation has no garment.
pub fn garment_crop(rgb: &image::RgbImage, seg: &Segmentation) -> image::RgbImage {
    let (w, h) = (seg.width, seg.height);
    let (mut x0, mut x1, mut y0, mut y1) = (w, 0, h, 0);
    for (i, l) in seg.labels.iter().enumerate() {
        if l.is_garment() {
            let (y, x) = (i / w, i % w);
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if x0 > x1 || rgb.width() as usize != w || rgb.height() as usize != h {
        return rgb.clone();
    }
    let (mx, my) = ((x1 - x0) / 10 + 2, (y1 - y0) / 10 + 2);
    let (x0, y0) = (x0.saturating_sub(mx), y0.saturating_sub(my));
    let (x1, y1) = ((x1 + mx).min(w - 1), (y1 + my).min(h - 1));
    image::imageops::crop_imm(
        rgb,
        x0 as u32,
        y0 as u32,
        (x1 - x0 + 1) as u32,
        (y1 - y0 + 1) as u32,
    )
    .to_image()
}

fn shrink(img: &image::RgbImage, max_side: u32) -> image::RgbImage {
    let (w, h) = img.dimensions();
    let m = w.max(h);
    if m <= max_side.max(1) {
        return img.clone();
    }
    let s = max_side as f32 / m as f32;
    image::imageops::resize(
        img,
        ((w as f32 * s).round() as u32).max(1),
        ((h as f32 * s).round() as u32).max(1),
        image::imageops::FilterType::Triangle,
    )
}
