//! The one small HTTP/1.1 client of the crate: `uavsearch emulate` and the
//! tests talk to the service through it. It is hyper's own connection
//! client over plain TCP (`http://` only), one connection per request
//! (`Connection: close`), which is all a vehicle emulator and a test
//! need: no pool, no TLS, no redirects.
//!
//! The one place under [`crate::protocol`] that does I/O; it knows the
//! service's payloads only as serde types.

use std::net::SocketAddr;

use axum::body::Bytes;
use axum::http::{HeaderMap, HeaderValue, Method, Request, header};
use http_body_util::{BodyExt, Full};
use hyper_util::rt::TokioIo;

/// What can go wrong talking to the service.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    #[error("bad server URL {0:?}: give http://HOST:PORT")]
    Url(String),
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("HTTP: {0}")]
    Http(String),
}

/// An answer: its status, headers and whole body.
#[derive(Clone, Debug)]
pub struct Response {
    pub status: u16,
    pub headers: HeaderMap,
    pub body: Bytes,
}

impl Response {
    /// The body as JSON (`Null` when it is not JSON).
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body).unwrap_or(serde_json::Value::Null)
    }

    /// The body as `T`.
    pub fn parse<T: serde::de::DeserializeOwned>(&self) -> Result<T, serde_json::Error> {
        serde_json::from_slice(&self.body)
    }

    /// The status line and headers as text (`HTTP/1.1 200`, then one
    /// `name: value` line per header, names in lower case).
    pub fn head(&self) -> String {
        let mut s = format!("HTTP/1.1 {}\r\n", self.status);
        for (k, v) in &self.headers {
            s.push_str(k.as_str());
            s.push_str(": ");
            s.push_str(&String::from_utf8_lossy(v.as_bytes()));
            s.push_str("\r\n");
        }
        s
    }
}

/// A client of one server.
#[derive(Clone, Debug)]
pub struct Client {
    /// `host:port`.
    authority: String,
    token: Option<String>,
}

impl Client {
    /// A client of `url` (`http://HOST:PORT`, an optional trailing `/`).
    pub fn new(url: &str) -> Result<Client, ClientError> {
        let rest = url
            .strip_prefix("http://")
            .ok_or_else(|| ClientError::Url(url.into()))?;
        let host = rest.trim_end_matches('/');
        if host.is_empty() || host.contains('/') {
            return Err(ClientError::Url(url.into()));
        }
        Ok(Client {
            authority: host.to_string(),
            token: None,
        })
    }

    /// A client of the server at `addr`.
    pub fn at(addr: SocketAddr) -> Client {
        Client {
            authority: addr.to_string(),
            token: None,
        }
    }

    /// Sends `Authorization: Bearer token` with every request.
    pub fn with_token(mut self, token: Option<String>) -> Client {
        self.token = token;
        self
    }

    /// One request on a connection of its own.
    pub async fn request(
        &self,
        method: &str,
        path: &str,
        headers: &[(&str, &str)],
        body: impl Into<Bytes>,
    ) -> Result<Response, ClientError> {
        let http = |e: &dyn std::fmt::Display| ClientError::Http(e.to_string());
        let stream = tokio::net::TcpStream::connect(&self.authority).await?;
        stream.set_nodelay(true)?;
        let (mut sender, conn) = hyper::client::conn::http1::handshake(TokioIo::new(stream))
            .await
            .map_err(|e| http(&e))?;
        tokio::spawn(async move {
            // Ends with the response (the server closes the connection).
            let _ = conn.await;
        });
        let body: Bytes = body.into();
        let method = Method::from_bytes(method.as_bytes()).map_err(|e| http(&e))?;
        let mut req = Request::builder()
            .method(method)
            .uri(path)
            .header(header::HOST, &self.authority)
            .header(header::CONNECTION, "close")
            .header(header::CONTENT_LENGTH, body.len());
        if let Some(t) = &self.token {
            req = req.header(header::AUTHORIZATION, format!("Bearer {t}"));
        }
        for (k, v) in headers {
            req = req.header(*k, HeaderValue::from_str(v).map_err(|e| http(&e))?);
        }
        let req = req.body(Full::new(body)).map_err(|e| http(&e))?;
        // The connection failing mid-request (the server went away) is a
        // transport error, as a refused connection is.
        let gone = |e: hyper::Error| ClientError::Io(std::io::Error::other(e));
        let res = sender.send_request(req).await.map_err(gone)?;
        let status = res.status().as_u16();
        let headers = res.headers().clone();
        let body = res.into_body().collect().await.map_err(gone)?.to_bytes();
        Ok(Response {
            status,
            headers,
            body,
        })
    }

    /// `GET path`.
    pub async fn get(&self, path: &str) -> Result<Response, ClientError> {
        self.request("GET", path, &[], Bytes::new()).await
    }

    /// `POST path` with a JSON body.
    pub async fn post_json<T: serde::Serialize + ?Sized>(
        &self,
        path: &str,
        body: &T,
    ) -> Result<Response, ClientError> {
        let text = serde_json::to_vec(body).map_err(|e| ClientError::Http(e.to_string()))?;
        self.request(
            "POST",
            path,
            &[("Content-Type", "application/json")],
            Bytes::from(text),
        )
        .await
    }
}
