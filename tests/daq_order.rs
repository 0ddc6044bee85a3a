//! The virtual rig, as an endpoint must: a command not newer than one already applied (UDP
//! reordered or repeated it) is ignored, so an enabling command delayed past a newer one cannot
//! move the valve; a probe starts a new session; a final null is always applied.

mod daq_support;

use std::net::UdpSocket;
use std::time::Duration;

use daq_support::*;
use epa::daq::protocol::{cmd, Frame, Kind};
use epa::daq::ServerMode;

struct Client {
    sock: UdpSocket,
}

impl Client {
    fn new(server: &Server) -> Self {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        sock.connect(server.addr).unwrap();
        sock.set_read_timeout(Some(Duration::from_millis(300))).unwrap();
        Client { sock }
    }

    fn send(&self, seq: u32, status: u32, u: f64) {
        self.sock.send(&Frame::command(seq, 0, status, 10_000, u).encode()).unwrap();
    }

    /// The sample answering the last command, or None within 300 ms.
    fn sample(&self) -> Option<Frame> {
        let mut buf = [0u8; 64];
        let n = self.sock.recv(&mut buf).ok()?;
        let f = Frame::decode(&buf[..n]).unwrap();
        assert_eq!(f.kind, Kind::Sample);
        Some(f)
    }
}

#[test]
fn a_command_older_than_one_applied_is_ignored() {
    let dir = tempfile::tempdir().unwrap();
    let server = spawn_server(dir.path(), "order", 0.2, ServerMode::Lockstep, vec![]);
    let c = Client::new(&server);
    c.send(0, cmd::PROBE, 0.0);
    let y0 = c.sample().expect("the probe's answer").value;
    c.send(1, cmd::ENABLE, 3.0);
    assert_eq!(c.sample().expect("command 1 is applied").ack, 1);
    c.send(3, cmd::ENABLE, 3.0);
    let s3 = c.sample().expect("command 3 is applied");
    assert_eq!(s3.ack, 3);
    assert!(s3.value > y0, "3 V moves the piston out: {} → {}", y0, s3.value);
    // Command 2 arrives late, and command 3 again: neither is applied, neither is answered.
    c.send(2, cmd::ENABLE, -5.0);
    assert!(c.sample().is_none(), "a late command is not applied");
    c.send(3, cmd::ENABLE, -5.0);
    assert!(c.sample().is_none(), "a repeated command is not applied");
    // The next new command is answered as if the two had never come: ack 4, the piston still out.
    c.send(4, cmd::ENABLE, 3.0);
    let s4 = c.sample().expect("command 4 is applied");
    assert_eq!(s4.ack, 4);
    assert!(s4.value > s3.value, "the −5 V of the late commands was not applied: {} → {}", s3.value, s4.value);
    // A new session starts with a probe: seq 1 is new again.
    c.send(0, cmd::PROBE, 0.0);
    assert!(c.sample().is_some(), "the probe is answered");
    c.send(1, cmd::ENABLE, 0.0);
    assert_eq!(c.sample().expect("command 1 of the new session is applied").ack, 1);
    // The final null is applied even when it is not newer (the server exits after it).
    c.send(1, cmd::FINAL, 0.0);
    let report = server.handle.join().unwrap();
    assert_eq!(report.out_of_order, 2, "{report:?}");
    assert_eq!(report.commands, 9, "{report:?}");
}
