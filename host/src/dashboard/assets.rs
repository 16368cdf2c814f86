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

/// Where `index.html` has the access token: the page's style sheet, module script and
/// import map carry it as a query parameter (a browser sends no header of the page's
/// choosing on those loads). The server writes its own token there, never one taken
/// from a request.
pub const TOKEN_SLOT: &str = "{{TOKEN}}";

/// The page, filled in.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Page {
    /// Its `Content-Type`.
    pub content_type: &'static str,
    /// Its bytes.
    pub body: Vec<u8>,
}

/// `index.html` with `token` (hex) in its [`TOKEN_SLOT`]s.
#[must_use]
pub fn page(token: &str) -> Page {
    let index = include_str!("../../assets/dashboard/index.html");
    Page {
        content_type: HTML,
        body: index.replace(TOKEN_SLOT, token).into_bytes(),
    }
}

/// The file served at `path`, if any (the page itself unfilled: see [`page`]).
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
        // Each file the page loads — style sheet, scripts, modules they import — is
        // asked for with the token: named with it in the page, or mapped to it.
        let token = "0123abcd".repeat(8);
        let page = String::from_utf8(page(&token).body).unwrap();
        assert!(!page.contains(TOKEN_SLOT));
        for file in [
            "style.css",
            "app.js",
            "arm3d.js",
            "plots.js",
            "vendor/three.module.min.js",
            "vendor/OrbitControls.js",
        ] {
            assert!(
                page.contains(&format!("{file}?token={token}\"")),
                "index.html loads {file} without the token"
            );
            assert!(asset(&format!("/{file}")).is_some(), "{file} is not served");
        }
        for p in [
            "/app.js",
            "/arm3d.js",
            "/plots.js",
            "/vendor/OrbitControls.js",
        ] {
            let text = std::str::from_utf8(asset(p).unwrap().body).unwrap();
            for m in text
                .split("from '")
                .skip(1)
                .filter_map(|rest| rest.split('\'').next())
            {
                assert!(
                    page.contains(&format!("\"{m}\": ")),
                    "the import map does not map {m} (imported by {p})"
                );
            }
        }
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
