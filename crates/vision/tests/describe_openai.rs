//! The OpenAI-compatible describer against a tiny local HTTP server thread (no network):
//! good reply, malformed then good, 500 then good, a server that never replies (timeout) and
//! a closed port (connection refused).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use vision::describe::OpenAiDescriber;
use vision::VisionError;

#[derive(Clone, Copy)]
enum Reply {
    Good,
    Fenced,
    Malformed,
    BadSchema,
    Status500,
    Hang,
}

const GOOD: &str = r#"{"category": "skirt", "skirt_like": true, "colour": "navy blue", "colour_rgb": [20, 30, 90], "texture": "solid", "material": "unknown", "length": "knee"}"#;

/// Serves one scripted reply per connection; returns the address and the request bodies seen.
fn serve(script: Vec<Reply>) -> (String, Arc<Mutex<Vec<String>>>) {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
    let addr = format!("http://{}", listener.local_addr().expect("addr"));
    let seen = Arc::new(Mutex::new(Vec::new()));
    let seen2 = seen.clone();
    std::thread::spawn(move || {
        for reply in script {
            let Ok((stream, _)) = listener.accept() else {
                return;
            };
            let mut reader = BufReader::new(stream);
            let mut line = String::new();
            let mut length = 0usize;
            let mut request_line = String::new();
            reader.read_line(&mut request_line).ok();
            loop {
                line.clear();
                if reader.read_line(&mut line).unwrap_or(0) == 0 || line.trim().is_empty() {
                    break;
                }
                if let Some(v) = line.to_ascii_lowercase().strip_prefix("content-length:") {
                    length = v.trim().parse().unwrap_or(0);
                }
            }
            let mut body = vec![0u8; length];
            reader.read_exact(&mut body).ok();
            seen2.lock().expect("lock").push(format!(
                "{}\n{}",
                request_line.trim(),
                String::from_utf8_lossy(&body)
            ));
            let content = match reply {
                Reply::Good => GOOD.to_string(),
                Reply::Fenced => format!("Here you go:\n```json\n{GOOD}\n```"),
                Reply::Malformed => "I think it is a skirt, probably blue.".to_string(),
                Reply::BadSchema => GOOD.replace("\"skirt_like\": true", "\"skirt_like\": \"yes\""),
                Reply::Status500 | Reply::Hang => String::new(),
            };
            let mut stream = reader.into_inner();
            match reply {
                Reply::Hang => {
                    std::thread::sleep(HANG);
                    continue;
                }
                Reply::Status500 => {
                    let b = "{\"error\": \"overloaded\"}";
                    let _ = write!(
                        stream,
                        "HTTP/1.1 500 Internal Server Error\r\nContent-Length: {}\r\n\r\n{b}",
                        b.len()
                    );
                }
                _ => {
                    let b = serde_json::json!({
                        "choices": [{"message": {"role": "assistant", "content": content}}]
                    })
                    .to_string();
                    let _ = write!(
                        stream,
                        "HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{b}",
                        b.len()
                    );
                }
            }
        }
    });
    (addr, seen)
}

/// How long a hanging reply waits before the server gives up on it.
const HANG: Duration = Duration::from_secs(6);

fn client(addr: &str) -> OpenAiDescriber {
    let mut c = OpenAiDescriber::new(addr, "test-vlm");
    c.timeout = Duration::from_millis(800);
    c.retries = 2;
    c
}

fn crop() -> image::RgbImage {
    image::RgbImage::from_pixel(40, 30, image::Rgb([20, 30, 90]))
}

#[test]
fn good_reply_is_parsed_and_request_is_openai_shaped() {
    let (addr, seen) = serve(vec![Reply::Good]);
    let d = client(&addr).describe_image(&crop()).expect("describe");
    assert_eq!(d.category, "skirt");
    assert!(d.skirt_like);
    assert_eq!(d.colour_rgb, [20, 30, 90]);
    assert_eq!(d.length.as_deref(), Some("knee"));
    assert!(d.source.starts_with("openai:test-vlm@"), "{}", d.source);
    let seen = seen.lock().expect("lock");
    assert_eq!(seen.len(), 1);
    let (line, body) = seen[0].split_once('\n').expect("request");
    assert_eq!(line, "POST /v1/chat/completions HTTP/1.1");
    let v: serde_json::Value = serde_json::from_str(body).expect("request json");
    assert_eq!(v["model"], "test-vlm");
    let parts = v["messages"][0]["content"]
        .as_array()
        .expect("content parts");
    assert_eq!(parts[0]["type"], "text");
    assert!(parts[0]["text"]
        .as_str()
        .expect("prompt")
        .contains("STRICT JSON"));
    assert_eq!(parts[1]["type"], "image_url");
    let url = parts[1]["image_url"]["url"].as_str().expect("url");
    assert!(
        url.starts_with("data:image/png;base64,iVBOR"),
        "{}",
        &url[..40]
    );
}

#[test]
fn code_fences_are_tolerated() {
    let (addr, _) = serve(vec![Reply::Fenced]);
    let d = client(&addr).describe_image(&crop()).expect("describe");
    assert_eq!(d.colour, "navy blue");
}

#[test]
fn malformed_then_good_and_bad_schema_then_good() {
    let (addr, seen) = serve(vec![Reply::Malformed, Reply::BadSchema, Reply::Good]);
    let d = client(&addr)
        .describe_image(&crop())
        .expect("describe after retries");
    assert_eq!(d.category, "skirt");
    assert_eq!(seen.lock().expect("lock").len(), 3);
}

#[test]
fn server_error_then_good() {
    let (addr, seen) = serve(vec![Reply::Status500, Reply::Good]);
    let d = client(&addr)
        .describe_image(&crop())
        .expect("describe after a 500");
    assert!(d.skirt_like);
    assert_eq!(seen.lock().expect("lock").len(), 2);
}

#[test]
fn always_malformed_gives_a_clear_error() {
    let (addr, _) = serve(vec![Reply::Malformed; 3]);
    let err = client(&addr)
        .describe_image(&crop())
        .expect_err("malformed");
    let msg = err.to_string();
    assert!(matches!(err, VisionError::Endpoint { .. }), "{msg}");
    assert!(msg.contains(&addr) && msg.contains("3 attempt"), "{msg}");
}

/// The timeout under test; the server hangs [`HANG`], far longer.
const HANG_TIMEOUT: Duration = Duration::from_millis(200);

#[test]
fn a_server_that_never_replies_times_out() {
    let (addr, _) = serve(vec![Reply::Hang]);
    let mut c = client(&addr);
    c.timeout = HANG_TIMEOUT;
    let t = Instant::now();
    let err = c.describe_image(&crop()).expect_err("timeout");
    let msg = err.to_string();
    // A timeout ends the call at once (no retry), after the timeout: the bound keeps a 10x
    // margin over the 200 ms checked, and stays below the server's hang, so a client that
    // waited the hang out fails.
    let took = t.elapsed();
    // The socket's read timeout is kept by the kernel's timer, which may fire up to a tick
    // (4 ms at 250 Hz; 10 ms allowed) before the deadline measured here.
    assert!(
        took + Duration::from_millis(10) >= HANG_TIMEOUT,
        "returned before the timeout: {took:?}"
    );
    assert!(took < 10 * HANG_TIMEOUT, "took {took:?}");
    assert!(HANG > 10 * HANG_TIMEOUT);
    assert!(msg.contains("timed out") && msg.contains(&addr), "{msg}");
}

#[test]
fn connection_refused_names_the_endpoint() {
    let port = {
        let l = TcpListener::bind("127.0.0.1:0").expect("bind");
        l.local_addr().expect("addr").port()
    };
    let addr = format!("http://127.0.0.1:{port}");
    let err = client(&addr).describe_image(&crop()).expect_err("refused");
    let msg = err.to_string();
    assert!(
        msg.contains(&addr) && msg.contains("cannot connect"),
        "{msg}"
    );
    let err = client("https://example.invalid")
        .describe_image(&crop())
        .expect_err("https");
    assert!(
        err.to_string().contains("https:// is not supported"),
        "{err}"
    );
}
