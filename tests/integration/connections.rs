//! Connections an unauthenticated client controls are bounded: a request head or body sent too
//! slowly, an idle keep-alive connection, and more connections than the cap. Raw sockets on
//! 127.0.0.1 against the in-process service with short limits.

use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;
use std::time::Duration;

use crate::support::common::temp_dir;
use crate::support::server::Server;

/// The service with limits short enough for a test (the defaults are seconds to minutes).
fn strict(name: &str, max_connections: usize) -> Server {
    Server::in_process(&temp_dir(name), |config| {
        config.workers = 0;
        config.connections.header_read = Duration::from_millis(500);
        config.connections.max_connections = max_connections;
        config.limits.body_read = Duration::from_millis(500);
    })
}

fn connect(server: &Server) -> TcpStream {
    let address = server.base.trim_start_matches("http://");
    let stream = TcpStream::connect(address).unwrap();
    // A bound on every read of the test: a connection the service keeps open fails the test
    // rather than hanging it.
    stream.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    stream
}

/// Reads until the service closes the connection; what it sent. Panics if it stays open.
fn read_until_closed(stream: &mut TcpStream) -> String {
    let mut received = Vec::new();
    let mut buffer = [0u8; 4096];
    loop {
        match stream.read(&mut buffer) {
            Ok(0) => return String::from_utf8_lossy(&received).into_owned(),
            Ok(n) => received.extend_from_slice(&buffer[..n]),
            Err(e) if e.kind() == ErrorKind::ConnectionReset => {
                return String::from_utf8_lossy(&received).into_owned()
            }
            Err(e) => panic!("the service kept the connection open ({e}); got {received:?}"),
        }
    }
}

#[test]
fn a_request_head_sent_too_slowly_is_cut_off() {
    let server = strict("slow-head", 64);
    let mut stream = connect(&server);
    stream.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n").unwrap();
    let received = read_until_closed(&mut stream);
    assert!(!received.contains("200 OK"), "{received}");
}

#[test]
fn an_idle_keep_alive_connection_is_closed() {
    let server = strict("idle", 64);
    let mut stream = connect(&server);
    stream.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
    let received = read_until_closed(&mut stream);
    assert!(received.starts_with("HTTP/1.1 200"), "{received}");
}

#[test]
fn a_body_sent_too_slowly_is_answered_408_problem_json() {
    let server = strict("slow-body", 64);
    let mut stream = connect(&server);
    stream
        .write_all(
            b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
              Content-Length: 1000\r\n\r\n{\"name\": ",
        )
        .unwrap();
    let received = read_until_closed(&mut stream);
    assert!(received.starts_with("HTTP/1.1 408"), "{received}");
    assert!(received.to_ascii_lowercase().contains("application/problem+json"), "{received}");
}

#[test]
fn beyond_the_connection_cap_clients_wait_and_healthz_answers_once_a_slot_frees() {
    let server = strict("cap", 2);
    // Two clients hold both slots with half-sent heads.
    let mut holders: Vec<TcpStream> = (0..2)
        .map(|_| {
            let mut stream = connect(&server);
            stream.write_all(b"GET /healthz HTTP/1.1\r\n").unwrap();
            stream
        })
        .collect();
    // Both are cut off by the header-read limit, which frees the slots ...
    for holder in &mut holders {
        read_until_closed(holder);
    }
    // ... so a third client is served.
    let mut third = connect(&server);
    third.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n").unwrap();
    let received = read_until_closed(&mut third);
    assert!(received.starts_with("HTTP/1.1 200"), "{received}");
}

#[test]
fn connections_over_the_cap_are_not_served_until_one_closes() {
    let server = Server::in_process(&temp_dir("cap-held"), |config| {
        config.workers = 0;
        config.connections.max_connections = 1;
    });
    // One keep-alive connection, served and held open.
    let mut held = connect(&server);
    held.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
    let mut buffer = [0u8; 1024];
    let n = held.read(&mut buffer).unwrap();
    assert!(String::from_utf8_lossy(&buffer[..n]).starts_with("HTTP/1.1 200"));
    // A second waits in the backlog: nothing is read from it while the first is open.
    let mut waiting = connect(&server);
    waiting.set_read_timeout(Some(Duration::from_millis(500))).unwrap();
    waiting.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n").unwrap();
    let early = waiting.read(&mut buffer);
    assert!(
        matches!(&early, Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut)),
        "served beyond the cap: {early:?}"
    );
    drop(held);
    waiting.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    let received = read_until_closed(&mut waiting);
    assert!(received.starts_with("HTTP/1.1 200"), "{received}");
}

#[test]
fn a_stop_waits_for_requests_in_flight_only_as_long_as_the_drain() {
    // A body that never completes, with a body-read limit far beyond the test: only the drain
    // can end the request, and the stop must not wait for the client.
    let server = Server::in_process(&temp_dir("drain"), |config| {
        config.workers = 0;
        config.limits.body_read = Duration::from_secs(600);
        config.connections.drain = Duration::from_millis(200);
    });
    let mut stream = connect(&server);
    stream
        .write_all(
            b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
              Content-Length: 1000\r\n\r\n{\"name\": ",
        )
        .unwrap();
    // The request is being read before the stop begins.
    std::thread::sleep(Duration::from_millis(300));
    let (stopped, stop) = std::sync::mpsc::channel();
    std::thread::spawn(move || stopped.send(server.stop()));
    let outcome = stop.recv_timeout(Duration::from_secs(60));
    assert!(matches!(outcome, Ok(Ok(()))), "the stop waited on the client: {outcome:?}");
    read_until_closed(&mut stream);
}
