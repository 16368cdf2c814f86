//! The event stream's fan-out: every open page gets each message, serialised once.
//! A page that stops reading loses messages (its queue is bounded), never slows the
//! device bridge; a page that went away is dropped at the next message.

use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex, PoisonError};

use super::protocol::ServerMsg;

/// How many messages a slow page may fall behind before it loses some.
const QUEUE: usize = 256;

#[derive(Default)]
struct Inner {
    subscribers: Vec<SyncSender<Arc<str>>>,
    /// What a page that opens now must see first: the latest hello and link state.
    hello: Option<Arc<str>>,
    link: Option<Arc<str>>,
}

/// Broadcasts [`ServerMsg`]s to the open event streams.
#[derive(Default)]
pub struct Hub {
    inner: Mutex<Inner>,
}

fn encode(msg: &ServerMsg) -> Arc<str> {
    // Serialising these plain structs cannot fail; an empty object keeps the stream valid.
    Arc::from(serde_json::to_string(msg).unwrap_or_else(|_| "{}".to_owned()))
}

impl Hub {
    /// A new hub with no pages.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        // A panicking publisher leaves the list as valid as before.
        self.inner.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// A new page's stream: the latest hello and link state first, then what comes.
    pub fn subscribe(&self) -> Receiver<Arc<str>> {
        let (tx, rx) = sync_channel(QUEUE);
        let mut inner = self.lock();
        for m in [&inner.hello, &inner.link].into_iter().flatten() {
            let _ = tx.try_send(m.clone());
        }
        inner.subscribers.push(tx);
        rx
    }

    /// Sends `msg` to every page (and keeps a hello or link message for pages that
    /// open later).
    pub fn publish(&self, msg: &ServerMsg) {
        let text = encode(msg);
        let mut inner = self.lock();
        match msg {
            ServerMsg::Hello { .. } => inner.hello = Some(text.clone()),
            ServerMsg::Link { .. } => inner.link = Some(text.clone()),
            ServerMsg::State(_) => {}
        }
        inner
            .subscribers
            .retain(|s| !matches!(s.try_send(text.clone()), Err(TrySendError::Disconnected(_))));
    }

    /// Pages with an open stream.
    #[must_use]
    pub fn pages(&self) -> usize {
        self.lock().subscribers.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn late_pages_get_the_hello_and_gone_pages_are_dropped() {
        let hub = Hub::new();
        let early = hub.subscribe();
        hub.publish(&ServerMsg::Link {
            connected: true,
            message: "up".into(),
        });
        assert!(early.try_recv().unwrap().contains("\"up\""));
        let late = hub.subscribe();
        assert!(late.try_recv().unwrap().contains("\"link\""));
        drop(early);
        hub.publish(&ServerMsg::Link {
            connected: false,
            message: "down".into(),
        });
        assert_eq!(hub.pages(), 1);
        assert!(late.try_recv().unwrap().contains("\"down\""));
    }
}
