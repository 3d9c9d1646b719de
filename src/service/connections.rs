//! The accept loop: HTTP/1.1 connections, each bounded in time and in number, so that clients
//! who open sockets and send nothing, or send a request a byte at a time, cannot hold the
//! process's file descriptors: the service (and `/healthz`) keeps answering.
//!
//! - the head of every request must arrive within `header_read`, counted from when the
//!   connection is ready for it: a keep-alive connection idle that long is closed too;
//! - its body within `ServiceLimits::body_read` (a slow body is answered 408; `http::app`);
//! - at most `max_connections` connections are open; further ones wait in the listen backlog
//!   until one closes (which the time limits guarantee);
//! - at shutdown, requests in flight have `drain` to finish; then their connections are closed,
//!   so that a stop never waits on a client.

use std::pin::pin;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tokio::net::TcpListener;
use tokio::sync::Semaphore;
use tokio_util::sync::CancellationToken;

/// Time and number limits of client connections.
#[derive(Debug, Clone, Copy)]
pub struct ConnectionLimits {
    /// For a request's head (request line and headers), and for a keep-alive connection's next
    /// request to begin.
    pub header_read: Duration,
    /// Open connections at once (keep it below the process's file-descriptor limit).
    pub max_connections: usize,
    /// At shutdown, for requests in flight to finish before their connections are closed.
    pub drain: Duration,
}

impl Default for ConnectionLimits {
    fn default() -> Self {
        Self {
            header_read: Duration::from_secs(10),
            max_connections: 512,
            drain: Duration::from_secs(30),
        }
    }
}

/// Serves `app` on `listener` until `shutdown`, then lets open requests finish within
/// `limits.drain` (event streams end on the same signal) and returns when every connection is
/// closed.
pub(super) async fn serve(
    listener: TcpListener,
    app: Router,
    limits: ConnectionLimits,
    shutdown: CancellationToken,
) -> std::io::Result<()> {
    let max = limits.max_connections.clamp(1, 1 << 20);
    let slots = Arc::new(Semaphore::new(max));
    loop {
        let slot = tokio::select! {
            slot = slots.clone().acquire_owned() => slot.expect("the semaphore is never closed"),
            _ = shutdown.cancelled() => break,
        };
        let stream = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok((stream, _)) => stream,
                Err(error) => {
                    // Out of descriptors or a connection reset before it was accepted: the
                    // listener itself is fine; breathe and go on.
                    tracing::warn!(%error, "accepting a connection failed");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
            _ = shutdown.cancelled() => break,
        };
        let _ = stream.set_nodelay(true);
        let service = TowerToHyperService::new(app.clone());
        let shutdown = shutdown.clone();
        tokio::spawn(async move {
            let _slot = slot;
            let mut builder = hyper::server::conn::http1::Builder::new();
            builder.timer(TokioTimer::new()).header_read_timeout(limits.header_read);
            let mut connection = pin!(builder.serve_connection(TokioIo::new(stream), service));
            tokio::select! {
                served = connection.as_mut() => {
                    if let Err(error) = served {
                        tracing::debug!(%error, "connection ended");
                    }
                }
                _ = shutdown.cancelled() => {
                    connection.as_mut().graceful_shutdown();
                    if tokio::time::timeout(limits.drain, connection).await.is_err() {
                        tracing::warn!(drain = ?limits.drain, "a request outlived the drain: closed");
                    }
                }
            }
        });
    }
    drop(listener);
    // Every connection gives its slot back when it closes.
    let _all = slots.acquire_many(max as u32).await;
    Ok(())
}
