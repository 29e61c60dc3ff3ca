//! A minimal host for the host-death tests: `--mode handshake` (default) opens the host
//! end of run `--run NAME`, waits for the firmware, completes a handshake, prints
//! `ready` and then sleeps until it is killed; `--mode open` opens the host end, prints
//! `ready` and sleeps without waiting for the firmware; `--mode none` opens nothing,
//! prints `ready` and sleeps (a host that dies before it ever attached).

use std::time::Duration;

use protocol::{ControllerConfig, ControllerKind, Hello, MAX_FRAME, Message};
use protocol_shm::{LinkConfig, Role, ShmLink};

fn main() {
    let (cfg, rest) = LinkConfig::from_args(std::env::args().skip(1)).expect("link flags");
    let mode = match rest.as_slice() {
        [] => "handshake".to_string(),
        [flag, m] if flag == "--mode" => m.clone(),
        other => panic!("unknown arguments {other:?}"),
    };
    let _link = match mode.as_str() {
        "none" => None,
        "open" => Some(ShmLink::open(Role::Host, &cfg).expect("open host end")),
        "handshake" => Some(handshake(&cfg)),
        other => panic!("unknown mode {other:?}"),
    };
    println!("ready");
    loop {
        std::thread::sleep(Duration::from_secs(1));
    }
}

fn handshake(cfg: &LinkConfig) -> ShmLink {
    let mut link = ShmLink::open(Role::Host, cfg).expect("open host end");
    link.wait_for_peer(Duration::from_secs(60))
        .expect("firmware attached");
    let hello = Hello::new(1, ControllerKind::CrillMlp, ControllerConfig::default(), 7);
    let mut buf = [0u8; MAX_FRAME];
    let n = protocol::encode(&Message::Hello(hello), &mut buf).expect("encode");
    link.send(&buf[..n]).expect("send Hello");
    let mut rx = [0u8; protocol_shm::FRAME_CAPACITY];
    let n = link
        .recv(&mut rx, Duration::from_secs(60))
        .expect("HelloAck");
    match protocol::decode(&rx[..n]) {
        Ok(Message::HelloAck(_)) => link,
        other => panic!("unexpected reply {other:?}"),
    }
}
