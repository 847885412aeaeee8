//! The page and the vendored libraries, embedded so `view` and `export-web` work offline:
//! three.js 0.180 (MIT) and Spark 2.2 (`@sparkjsdev/spark`, MIT), their licences beside them.

/// One embedded file: its path under the page's folder, its MIME type and its bytes.
pub struct Asset {
    /// Path relative to the page (`index.html`, `vendor/spark.module.min.js`, ...).
    pub path: &'static str,
    /// Content type.
    pub mime: &'static str,
    /// The bytes.
    pub bytes: &'static [u8],
}

macro_rules! asset {
    ($path:literal, $mime:literal) => {
        Asset {
            path: $path,
            mime: $mime,
            bytes: include_bytes!(concat!("../assets/", $path)),
        }
    };
}

/// Every file the page needs.
pub const ASSETS: &[Asset] = &[
    asset!("index.html", "text/html; charset=utf-8"),
    asset!("viewer.js", "text/javascript; charset=utf-8"),
    asset!(
        "vendor/three.module.min.js",
        "text/javascript; charset=utf-8"
    ),
    asset!("vendor/three.core.min.js", "text/javascript; charset=utf-8"),
    asset!(
        "vendor/spark.module.min.js",
        "text/javascript; charset=utf-8"
    ),
    asset!(
        "vendor/addons/postprocessing/Pass.js",
        "text/javascript; charset=utf-8"
    ),
    asset!(
        "vendor/addons/controls/OrbitControls.js",
        "text/javascript; charset=utf-8"
    ),
    asset!(
        "vendor/addons/loaders/GLTFLoader.js",
        "text/javascript; charset=utf-8"
    ),
    asset!(
        "vendor/addons/utils/BufferGeometryUtils.js",
        "text/javascript; charset=utf-8"
    ),
    asset!("vendor/LICENSE.three", "text/plain; charset=utf-8"),
    asset!("vendor/LICENSE.spark", "text/plain; charset=utf-8"),
];

/// The embedded file at `path`, if any.
pub fn find(path: &str) -> Option<&'static Asset> {
    ASSETS.iter().find(|a| a.path == path)
}
