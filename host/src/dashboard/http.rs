//! Just enough HTTP/1.1 for a page on the same machine: requests with a
//! `Content-Length` body (no chunked uploads), responses with a length, keep-alive, and
//! one long response kind — a server-sent event stream. Sizes are bounded: 16 KiB of
//! request head, 64 KiB of body.
//!
//! Three checks stand between a client and the arm. Every request must carry the
//! server's access token (a random value made at each launch and printed in the page's
//! address, `/?token=HEX`): in the `X-Chasles-Token` header or the `token` query
//! parameter, compared in constant time — loopback TCP says nothing about who connects,
//! so without it any account on the machine could clear an e-stop with one `curl`.
//! The `Host` header must name this server (a DNS-rebinding page on another name is
//! refused), and a command must be a JSON `POST` whose `Origin`, when the browser sends
//! one, is this server — so another site open in the same browser cannot jog the arm
//! (a cross-site JSON `POST` needs a CORS preflight, which this server never grants).

use std::io::{self, BufRead, Read, Write};

/// Longest request head (request line and headers).
pub const MAX_HEAD: usize = 16 * 1024;
/// Longest request body.
pub const MAX_BODY: usize = 64 * 1024;

/// Why a request could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum HttpError {
    /// The head or the body is over its limit.
    #[error("request too large")]
    TooLarge,
    /// Not an HTTP/1.x request this server understands.
    #[error("malformed request: {0}")]
    Malformed(&'static str),
    /// The connection failed.
    #[error(transparent)]
    Io(#[from] io::Error),
}

/// One request.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Request {
    /// `GET`, `POST`, ...
    pub method: String,
    /// The path, without the query.
    pub path: String,
    /// The query (what follows `?`, without it; empty when there is none).
    pub query: String,
    /// Headers, names lower-cased.
    pub headers: Vec<(String, String)>,
    /// The body.
    pub body: Vec<u8>,
}

impl Request {
    /// The first header called `name` (lower case).
    #[must_use]
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }

    /// The value of the query parameter `name` (as written: no percent-decoding).
    #[must_use]
    pub fn query_param(&self, name: &str) -> Option<&str> {
        self.query
            .split('&')
            .filter_map(|kv| kv.split_once('='))
            .find(|(k, _)| *k == name)
            .map(|(_, v)| v)
    }

    /// Whether the client asked to close the connection after this request.
    #[must_use]
    pub fn wants_close(&self) -> bool {
        self.header("connection")
            .is_some_and(|v| v.eq_ignore_ascii_case("close"))
    }
}

/// Reads one line (up to `\n`) into `line`, counting it against `budget`.
fn read_line(
    r: &mut impl BufRead,
    line: &mut Vec<u8>,
    budget: &mut usize,
) -> Result<usize, HttpError> {
    line.clear();
    let limit = u64::try_from(*budget).unwrap_or(u64::MAX).saturating_add(1);
    let n = Read::take(&mut *r, limit).read_until(b'\n', line)?;
    if n > *budget {
        return Err(HttpError::TooLarge);
    }
    *budget -= n;
    Ok(n)
}

/// Reads the next request; `None` when the client closed the connection between
/// requests.
///
/// # Errors
/// [`HttpError`] for an oversized or malformed request or a failed read.
pub fn read_request(r: &mut impl BufRead) -> Result<Option<Request>, HttpError> {
    let mut budget = MAX_HEAD;
    let mut line = Vec::new();
    // Tolerate blank lines before a request (RFC 9112 §2.2).
    loop {
        if read_line(r, &mut line, &mut budget)? == 0 {
            return Ok(None);
        }
        if !line.trim_ascii().is_empty() {
            break;
        }
    }
    let text = std::str::from_utf8(&line).map_err(|_| HttpError::Malformed("request line"))?;
    let mut parts = text.split_ascii_whitespace();
    let (Some(method), Some(target), Some(version), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Err(HttpError::Malformed("request line"));
    };
    if !version.starts_with("HTTP/1.") {
        return Err(HttpError::Malformed("HTTP version"));
    }
    let (path, query) = target.split_once('?').unwrap_or((target, ""));
    let (path, query) = (path.to_owned(), query.to_owned());
    let method = method.to_owned();
    let mut headers = Vec::new();
    loop {
        if read_line(r, &mut line, &mut budget)? == 0 {
            return Err(HttpError::Malformed("connection closed in the headers"));
        }
        let l = line.trim_ascii();
        if l.is_empty() {
            break;
        }
        let l = std::str::from_utf8(l).map_err(|_| HttpError::Malformed("header"))?;
        let (name, value) = l.split_once(':').ok_or(HttpError::Malformed("header"))?;
        headers.push((name.trim().to_ascii_lowercase(), value.trim().to_owned()));
    }
    let mut req = Request {
        method,
        path,
        query,
        headers,
        body: Vec::new(),
    };
    if req.header("transfer-encoding").is_some() {
        return Err(HttpError::Malformed(
            "chunked request bodies are not accepted",
        ));
    }
    let len = match req.header("content-length") {
        None => 0,
        Some(v) => v
            .parse::<usize>()
            .map_err(|_| HttpError::Malformed("content-length"))?,
    };
    if len > MAX_BODY {
        return Err(HttpError::TooLarge);
    }
    req.body = vec![0; len];
    r.read_exact(&mut req.body)?;
    Ok(Some(req))
}

/// Writes a complete response.
///
/// # Errors
/// A failed write.
pub fn respond(
    w: &mut impl Write,
    status: u16,
    content_type: &str,
    body: &[u8],
    close: bool,
) -> io::Result<()> {
    let reason = match status {
        200 => "OK",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        413 => "Payload Too Large",
        415 => "Unsupported Media Type",
        503 => "Service Unavailable",
        504 => "Gateway Timeout",
        _ => "Error",
    };
    write!(
        w,
        "HTTP/1.1 {status} {reason}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\n\
         Cache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\n\
         Referrer-Policy: no-referrer\r\n{}\r\n",
        body.len(),
        if close { "Connection: close\r\n" } else { "" }
    )?;
    w.write_all(body)?;
    w.flush()
}

/// Starts a server-sent event stream (the connection then belongs to it).
///
/// # Errors
/// A failed write.
pub fn start_events(w: &mut impl Write) -> io::Result<()> {
    w.write_all(
        b"HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\n\
          Connection: close\r\nX-Accel-Buffering: no\r\n\r\nretry: 500\n\n",
    )?;
    w.flush()
}

/// Sends one event whose data is `json` (one line).
///
/// # Errors
/// A failed write (the page went away).
pub fn send_event(w: &mut impl Write, json: &str) -> io::Result<()> {
    w.write_all(b"data: ")?;
    w.write_all(json.as_bytes())?;
    w.write_all(b"\n\n")?;
    w.flush()
}

/// A comment line: keeps proxies quiet and finds a page that went away.
///
/// # Errors
/// A failed write.
pub fn send_comment(w: &mut impl Write) -> io::Result<()> {
    w.write_all(b": keep-alive\n\n")?;
    w.flush()
}

/// Whether `host` (a `Host` header) names this server: `localhost`, a loopback
/// address, or the address it listens on, with its port.
#[must_use]
pub fn host_allowed(host: &str, listen: std::net::SocketAddr) -> bool {
    let (name, port) = if let Some(rest) = host.strip_prefix('[') {
        match rest.split_once(']') {
            Some((n, tail)) => (
                n,
                tail.strip_prefix(':')
                    .map_or(Some(80), |p| p.parse::<u16>().ok()),
            ),
            None => return false,
        }
    } else {
        match host.rsplit_once(':') {
            Some((n, p)) => (n, p.parse::<u16>().ok()),
            None => (host, Some(80)),
        }
    };
    if port != Some(listen.port()) {
        return false;
    }
    if name.eq_ignore_ascii_case("localhost") {
        return true;
    }
    match name.parse::<std::net::IpAddr>() {
        Ok(ip) => ip.is_loopback() || ip == listen.ip(),
        Err(_) => false,
    }
}

/// The header that carries the access token on the page's `fetch` requests.
pub const TOKEN_HEADER: &str = "x-chasles-token";

/// The query parameter that carries it where no header can be set: the page's
/// address, its scripts and style sheet, the event stream.
pub const TOKEN_PARAM: &str = "token";

/// Whether `a` and `b` are equal, in a time that depends on their lengths only (the
/// token's length is no secret; where the first difference is, is).
#[must_use]
pub fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    let diff = a
        .iter()
        .zip(b)
        .fold(0u8, |acc, (x, y)| std::hint::black_box(acc | (x ^ y)));
    diff == 0
}

/// Whether the request carries `token`, in the [`TOKEN_HEADER`] header or the
/// [`TOKEN_PARAM`] query parameter.
#[must_use]
pub fn token_allowed(req: &Request, token: &str) -> bool {
    [req.header(TOKEN_HEADER), req.query_param(TOKEN_PARAM)]
        .into_iter()
        .flatten()
        .any(|given| constant_time_eq(given.as_bytes(), token.as_bytes()))
}

/// Whether a command request may act: JSON, and from a page of this server.
#[must_use]
pub fn command_allowed(req: &Request) -> bool {
    let json = req.header("content-type").is_some_and(|v| {
        v.split(';')
            .next()
            .is_some_and(|t| t.trim().eq_ignore_ascii_case("application/json"))
    });
    let same_origin = match (req.header("origin"), req.header("host")) {
        (None, _) => true,
        (Some(o), Some(h)) => o.strip_prefix("http://").is_some_and(|rest| rest == h),
        (Some(_), None) => false,
    };
    json && same_origin
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Option<Request>, HttpError> {
        read_request(&mut io::BufReader::new(s.as_bytes()))
    }

    #[test]
    fn reads_requests_with_bodies_and_keeps_alive() {
        let two = "POST /api/command?x=1 HTTP/1.1\r\nHost: 127.0.0.1:8080\r\nContent-Type: application/json\r\nContent-Length: 17\r\n\r\n{\"type\":\"estop\"}\nGET / HTTP/1.1\r\nHost: x\r\n\r\n";
        let mut r = io::BufReader::new(two.as_bytes());
        let a = read_request(&mut r).unwrap().unwrap();
        assert_eq!(a.method, "POST");
        assert_eq!(a.path, "/api/command");
        assert_eq!(a.query, "x=1");
        assert_eq!(a.query_param("x"), Some("1"));
        assert_eq!(a.query_param("token"), None);
        assert_eq!(a.body, b"{\"type\":\"estop\"}\n");
        assert_eq!(a.header("content-type"), Some("application/json"));
        let b = read_request(&mut r).unwrap().unwrap();
        assert_eq!((b.method.as_str(), b.path.as_str()), ("GET", "/"));
        assert!(read_request(&mut r).unwrap().is_none());
    }

    #[test]
    fn refuses_what_it_does_not_read() {
        assert!(matches!(
            parse("GARBAGE\r\n\r\n"),
            Err(HttpError::Malformed(_))
        ));
        assert!(matches!(
            parse("GET / SPDY/3\r\n\r\n"),
            Err(HttpError::Malformed(_))
        ));
        let big = format!("GET / HTTP/1.1\r\nX: {}\r\n\r\n", "a".repeat(MAX_HEAD));
        assert!(matches!(parse(&big), Err(HttpError::TooLarge)));
        let body = format!(
            "POST / HTTP/1.1\r\nContent-Length: {}\r\n\r\n",
            MAX_BODY + 1
        );
        assert!(matches!(parse(&body), Err(HttpError::TooLarge)));
        let chunked = "POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n";
        assert!(matches!(parse(chunked), Err(HttpError::Malformed(_))));
    }

    #[test]
    fn only_this_server_and_its_pages_may_command() {
        let listen: std::net::SocketAddr = "127.0.0.1:8080".parse().unwrap();
        assert!(host_allowed("127.0.0.1:8080", listen));
        assert!(host_allowed("localhost:8080", listen));
        assert!(host_allowed("[::1]:8080", listen));
        assert!(!host_allowed("evil.example:8080", listen));
        assert!(!host_allowed("127.0.0.1:9090", listen));
        let req = |headers: &[(&str, &str)]| Request {
            method: "POST".into(),
            path: "/api/command".into(),
            query: String::new(),
            headers: headers
                .iter()
                .map(|(a, b)| ((*a).to_owned(), (*b).to_owned()))
                .collect(),
            body: Vec::new(),
        };
        let host = ("host", "127.0.0.1:8080");
        let json = ("content-type", "application/json");
        assert!(command_allowed(&req(&[host, json])));
        assert!(command_allowed(&req(&[
            host,
            json,
            ("origin", "http://127.0.0.1:8080")
        ])));
        assert!(!command_allowed(&req(&[
            host,
            json,
            ("origin", "http://evil.example")
        ])));
        assert!(!command_allowed(&req(&[
            host,
            ("content-type", "text/plain")
        ])));
    }

    #[test]
    fn the_token_is_needed_in_the_header_or_the_query() {
        let token = "00ff".repeat(8);
        let req = |query: &str, headers: &[(&str, &str)]| Request {
            method: "GET".into(),
            path: "/".into(),
            query: query.into(),
            headers: headers
                .iter()
                .map(|(a, b)| ((*a).to_owned(), (*b).to_owned()))
                .collect(),
            body: Vec::new(),
        };
        assert!(!token_allowed(&req("", &[]), &token));
        assert!(token_allowed(&req(&format!("token={token}"), &[]), &token));
        assert!(token_allowed(
            &req(&format!("a=b&token={token}"), &[]),
            &token
        ));
        assert!(token_allowed(&req("", &[(TOKEN_HEADER, &token)]), &token));
        let wrong = format!("{}0", &token[..token.len() - 1]);
        assert!(!token_allowed(&req(&format!("token={wrong}"), &[]), &token));
        assert!(!token_allowed(&req("", &[(TOKEN_HEADER, &wrong)]), &token));
        // A prefix, an empty value, a longer value, another parameter's name.
        assert!(!token_allowed(
            &req(&format!("token={}", &token[..8]), &[]),
            &token
        ));
        assert!(!token_allowed(&req("token=", &[]), &token));
        assert!(!token_allowed(
            &req(&format!("token={token}0"), &[]),
            &token
        ));
        assert!(!token_allowed(
            &req(&format!("xtoken={token}"), &[]),
            &token
        ));
        assert!(constant_time_eq(b"", b""));
        assert!(!constant_time_eq(b"a", b"b"));
    }
}
