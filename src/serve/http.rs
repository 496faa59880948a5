//! The HTTP side: which paths exist, which are refused, and the responses.
//!
//! Only `GET` is served, and only the fixed paths of the page, the built asset, the
//! state and the mask textures of the current build (by their exact names). Anything
//! that could name a file elsewhere — a `..` or `.` segment, a backslash, a percent
//! escape, an empty segment, an absolute-form or `*` target — is refused before routing:
//! nothing here ever opens a file, but a refusal is clearer than a 404 that could change
//! meaning if a route were added.

use std::sync::Arc;

use serde_json::json;

use super::{Shared, Snapshot};

/// The page, embedded: (path, content type, bytes).
const PAGE: &[(&str, &str, &[u8])] = &[
    ("/", "text/html; charset=utf-8", include_bytes!("../../web/index.html")),
    ("/index.html", "text/html; charset=utf-8", include_bytes!("../../web/index.html")),
    ("/viewer.js", "text/javascript; charset=utf-8", include_bytes!("../../web/viewer.js")),
    ("/glb.js", "text/javascript; charset=utf-8", include_bytes!("../../web/glb.js")),
    ("/animation.js", "text/javascript; charset=utf-8", include_bytes!("../../web/animation.js")),
    ("/mesh.vert", "text/plain; charset=utf-8", include_bytes!("../../web/mesh.vert")),
    ("/mesh.frag", "text/plain; charset=utf-8", include_bytes!("../../web/mesh.frag")),
    ("/style.css", "text/css; charset=utf-8", include_bytes!("../../web/style.css")),
];

/// Where a request goes.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum Route {
    /// An embedded page file (index into [`PAGE`]).
    Page(usize),
    /// The current build's GLB.
    Asset,
    /// The build number, error and description.
    State,
    /// A mask texture of the current build, by its path relative to the asset.
    File(String),
}

/// A refused request: status and reason.
pub(crate) type Refusal = (u16, &'static str);

/// Routes a request line's method and target.
pub(crate) fn route(method: &str, target: &str) -> Result<Route, Refusal> {
    if method != "GET" {
        return Err((405, "only GET is served"));
    }
    let Some(rest) = target.strip_prefix('/') else {
        return Err((400, "the request target must be a path starting with /"));
    };
    let path = rest.split(['?', '#']).next().unwrap_or("");
    if path.contains(['\\', '%', '\0']) || path.chars().any(char::is_control) {
        return Err((400, "escapes, backslashes and control characters are refused"));
    }
    if !path.is_empty() && path.split('/').any(|s| s.is_empty() || s == "." || s == "..") {
        return Err((400, "empty, . and .. path segments are refused"));
    }
    let full = format!("/{path}");
    if let Some(i) = PAGE.iter().position(|(p, _, _)| *p == full) {
        return Ok(Route::Page(i));
    }
    match full.as_str() {
        "/asset.glb" => Ok(Route::Asset),
        "/state.json" => Ok(Route::State),
        _ => match full.strip_prefix("/files/") {
            Some(file) => Ok(Route::File(file.to_owned())),
            None => Err((404, "no such page")),
        },
    }
}

/// A whole response, its body shared with the snapshot so that answering copies nothing
/// under the lock.
#[derive(Debug, Clone)]
pub(super) struct Response {
    /// The status code.
    pub status: u16,
    /// The `Content-Type`.
    pub content_type: &'static str,
    /// The body.
    pub body: Arc<[u8]>,
}

impl Response {
    fn bytes(status: u16, content_type: &'static str, body: Arc<[u8]>) -> Response {
        Response { status, content_type, body }
    }

    /// A plain-text response (refusals and errors).
    pub fn text(status: u16, message: &str) -> Response {
        Response::bytes(status, "text/plain; charset=utf-8", message.as_bytes().into())
    }

    /// The status line and headers; `keep_alive` says whether the connection stays open.
    pub fn head(&self, keep_alive: bool) -> String {
        let reason = match self.status {
            200 => "OK",
            400 => "Bad Request",
            403 => "Forbidden",
            404 => "Not Found",
            405 => "Method Not Allowed",
            408 => "Request Timeout",
            431 => "Request Header Fields Too Large",
            503 => "Service Unavailable",
            _ => "Error",
        };
        let allow = if self.status == 405 { "Allow: GET\r\n" } else { "" };
        format!(
            "HTTP/1.1 {} {reason}\r\nContent-Type: {}\r\nContent-Length: {}\r\nCache-Control: no-store\r\n\
             X-Content-Type-Options: nosniff\r\n{allow}Connection: {}\r\n\r\n",
            self.status,
            self.content_type,
            self.body.len(),
            if keep_alive { "keep-alive" } else { "close" },
        )
    }
}

/// The state the page polls: build numbers, the last error, the snapshot's description.
fn state_json(shared: &Shared) -> Vec<u8> {
    let (build, attempts, snapshot, error) = {
        let state = shared.lock().unwrap_or_else(|p| p.into_inner());
        (state.build, state.attempts, state.snapshot.clone(), state.error.clone())
    };
    let (description, warnings, files) = match &snapshot {
        Some(s) => {
            (s.description.clone(), s.warnings.clone(), s.files.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>())
        }
        None => (serde_json::Value::Null, Vec::new(), Vec::new()),
    };
    let value = json!({
        "build": build,
        "attempts": attempts,
        "error": error,
        "warnings": warnings,
        "files": files,
        "scene": description,
    });
    serde_json::to_vec(&value).unwrap_or_default()
}

fn current(shared: &Shared) -> Option<Arc<Snapshot>> {
    shared.lock().unwrap_or_else(|p| p.into_inner()).snapshot.clone()
}

/// The response to one request line.
pub(super) fn answer(method: &str, target: &str, shared: &Shared) -> Response {
    match route(method, target) {
        Err((status, reason)) => Response::text(status, reason),
        Ok(Route::Page(i)) => Response::bytes(200, PAGE[i].1, PAGE[i].2.into()),
        Ok(Route::State) => Response::bytes(200, "application/json", state_json(shared).into()),
        Ok(Route::Asset) => match current(shared) {
            Some(s) => Response::bytes(200, "model/gltf-binary", s.glb.clone()),
            None => Response::text(404, "no build has succeeded yet"),
        },
        Ok(Route::File(name)) => {
            match current(shared).and_then(|s| s.files.iter().find(|(p, _)| *p == name).cloned()) {
                Some((_, data)) => Response::bytes(200, "image/png", data),
                None => Response::text(404, "no such file in this build"),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn routes_and_refusals() {
        assert_eq!(route("GET", "/"), Ok(Route::Page(0)));
        assert_eq!(route("GET", "/asset.glb?build=3"), Ok(Route::Asset));
        assert_eq!(route("GET", "/state.json"), Ok(Route::State));
        assert_eq!(route("GET", "/files/masks/face.png"), Ok(Route::File("masks/face.png".into())));
        for bad in ["/../etc/passwd", "/files/../x", "/files/./x", "//etc/passwd", "/a\\b", "/%2e%2e/x", "/files//x"] {
            assert_eq!(route("GET", bad).map_err(|e| e.0), Err(400), "{bad}");
        }
        for bad in ["http://127.0.0.1/asset.glb", "*", "etc/passwd", ""] {
            assert_eq!(route("GET", bad).map_err(|e| e.0), Err(400), "{bad}");
        }
        assert_eq!(route("GET", "/etc/passwd").map_err(|e| e.0), Err(404));
        for method in ["POST", "PUT", "DELETE", "HEAD", "OPTIONS"] {
            assert_eq!(route(method, "/").map_err(|e| e.0), Err(405), "{method}");
        }
    }
}
