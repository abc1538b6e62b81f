//! A UDP relay between the daemon's driver and the emulated arm, on
//! loopback: it forwards both ways, can cut the link silently (no `Bye`:
//! packets just stop), keeps the arm's last datagrams for replays and can
//! inject datagrams as if from the arm. [`Relay`] is pumped by its caller
//! (the driver tests pump it between cycles); [`RelayThread`] pumps one from
//! a thread of its own (for a `mimicd` process).

// Helpers outside `#[test]` functions unwrap too; clippy.toml's
// `allow-unwrap-in-tests` covers only the test functions themselves.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use mimic_shm_types::udp::{self, Packet};

/// A relay between driver and emulator, pumped from the test thread: it
/// forwards both ways, keeps the arm's last datagrams for replays, can inject
/// datagrams as if from the arm, and can cut the link.
pub struct Relay {
    socket: UdpSocket,
    arm: SocketAddr,
    driver: Option<SocketAddr>,
    pub cut: bool,
    /// The arm's datagrams, newest last (at most 64).
    history: Vec<Vec<u8>>,
}

impl Relay {
    pub fn new(arm: SocketAddr) -> Relay {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        socket.set_nonblocking(true).unwrap();
        Relay {
            socket,
            arm,
            driver: None,
            cut: false,
            history: Vec::new(),
        }
    }

    pub fn addr(&self) -> SocketAddr {
        self.socket.local_addr().unwrap()
    }

    pub fn pump(&mut self) {
        let mut buf = [0u8; 2048];
        for _ in 0..256 {
            let Ok((n, from)) = self.socket.recv_from(&mut buf) else {
                break;
            };
            if self.cut {
                continue;
            }
            if from == self.arm {
                self.history.push(buf[..n].to_vec());
                if self.history.len() > 64 {
                    self.history.remove(0);
                }
                if let Some(driver) = self.driver {
                    let _ = self.socket.send_to(&buf[..n], driver);
                }
            } else {
                self.driver = Some(from);
                let _ = self.socket.send_to(&buf[..n], self.arm);
            }
        }
    }

    /// Sends `bytes` to the driver as if from the arm.
    pub fn inject(&self, bytes: &[u8]) {
        self.socket.send_to(bytes, self.driver.unwrap()).unwrap();
    }

    /// The arm's `back`-th newest state datagram (0: the newest).
    pub fn state(&self, back: usize) -> Vec<u8> {
        self.history
            .iter()
            .rev()
            .filter(|d| matches!(udp::decode(d), Ok(Packet::State(_))))
            .nth(back)
            .unwrap()
            .clone()
    }
}

/// A [`Relay`] pumped from a thread of its own; stopped on drop.
pub struct RelayThread {
    /// The address the daemon talks to.
    pub addr: SocketAddr,
    cut: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl RelayThread {
    pub fn start(arm: SocketAddr) -> RelayThread {
        let mut relay = Relay::new(arm);
        // Wait for datagrams instead of polling: the first of each pump
        // waits up to 5 ms.
        relay.socket.set_nonblocking(false).unwrap();
        relay
            .socket
            .set_read_timeout(Some(Duration::from_millis(5)))
            .unwrap();
        let addr = relay.addr();
        let cut = Arc::new(AtomicBool::new(false));
        let stop = Arc::new(AtomicBool::new(false));
        let (c, st) = (Arc::clone(&cut), Arc::clone(&stop));
        let thread = std::thread::spawn(move || {
            while !st.load(Ordering::Relaxed) {
                relay.cut = c.load(Ordering::Relaxed);
                relay.pump();
            }
        });
        RelayThread {
            addr,
            cut,
            stop,
            thread: Some(thread),
        }
    }

    /// Cuts the link (`true`) or restores it.
    pub fn set_cut(&self, cut: bool) {
        self.cut.store(cut, Ordering::Relaxed);
    }
}

impl Drop for RelayThread {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
