//! The page's files, compiled into the binary: the dashboard needs no network, no
//! CDN and no files beside the binary at run time. three.js is vendored from the npm
//! registry (`host/assets/vendor/README.md` says which version and how to refresh it).

/// One embedded file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Asset {
    /// Its `Content-Type`.
    pub content_type: &'static str,
    /// Its bytes.
    pub body: &'static [u8],
}

const HTML: &str = "text/html; charset=utf-8";
const JS: &str = "text/javascript; charset=utf-8";
const CSS: &str = "text/css; charset=utf-8";

/// The file served at `path`, if any.
#[must_use]
pub fn asset(path: &str) -> Option<Asset> {
    let (content_type, body): (&str, &[u8]) = match path {
        "/" | "/index.html" => (HTML, include_bytes!("../../assets/dashboard/index.html")),
        "/style.css" => (CSS, include_bytes!("../../assets/dashboard/style.css")),
        "/app.js" => (JS, include_bytes!("../../assets/dashboard/app.js")),
        "/arm3d.js" => (JS, include_bytes!("../../assets/dashboard/arm3d.js")),
        "/plots.js" => (JS, include_bytes!("../../assets/dashboard/plots.js")),
        "/vendor/three.module.min.js" => (
            JS,
            include_bytes!("../../assets/vendor/three/three.module.min.js"),
        ),
        "/vendor/OrbitControls.js" => (
            JS,
            include_bytes!("../../assets/vendor/three/OrbitControls.js"),
        ),
        _ => return None,
    };
    Some(Asset { content_type, body })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_and_what_it_imports_are_embedded() {
        let index = std::str::from_utf8(asset("/").unwrap().body).unwrap();
        for needed in ["app.js", "style.css", "./vendor/three.module.min.js"] {
            assert!(index.contains(needed), "index.html does not load {needed}");
        }
        let app = std::str::from_utf8(asset("/app.js").unwrap().body).unwrap();
        for m in ["./arm3d.js", "./plots.js"] {
            assert!(app.contains(m), "app.js does not import {m}");
            assert!(asset(&m[1..]).is_some(), "{m} is not served");
        }
        assert!(asset("/vendor/three.module.min.js").unwrap().body.len() > 100_000);
        assert!(asset("/../Cargo.toml").is_none());
        // No file the page loads comes from another host.
        for p in ["/", "/app.js", "/arm3d.js", "/plots.js"] {
            let text = std::str::from_utf8(asset(p).unwrap().body).unwrap();
            assert!(
                !text.contains("https://") && !text.contains("http://"),
                "{p} loads from the network"
            );
        }
    }
}
