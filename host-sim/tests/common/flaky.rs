//! `Flaky`: a transport that loses the board on chosen exchanges (as a crashed
//! firmware process would) and restarts it as a fresh in-process board. Shared by the
//! driver, laps and critic recovery tests (`#[path = "common/flaky.rs"] mod flaky;`).

use host_sim::link::{InProc, LinkError, Transport};
use protocol::Message;

/// Loses the board on the exchanges in `fail_at` (counted from 1).
pub struct Flaky {
    /// The board it forwards to.
    pub inner: InProc,
    /// Exchanges so far.
    pub exchanges: u64,
    /// Exchanges that fail with `PeerLost`.
    pub fail_at: Vec<u64>,
}

impl Transport for Flaky {
    fn exchange(&mut self, request: &Message) -> Result<Message, LinkError> {
        self.exchanges += 1;
        if self.fail_at.contains(&self.exchanges) {
            return Err(LinkError::PeerLost {
                detail: format!("injected at exchange {}", self.exchanges),
            });
        }
        self.inner.exchange(request)
    }
    fn name(&self) -> &str {
        "flaky"
    }
    fn restart(&mut self) -> Result<(), LinkError> {
        self.inner.restart()
    }
}
