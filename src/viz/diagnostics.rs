//! Rerun reports some failures only as log events on its own threads: the file writer that hits
//! a full disk, a stream server whose port was taken. Without a subscriber those events vanish
//! and a run would go on writing into nothing. This shows rerun's warnings and errors to the
//! user (above the status line) and keeps the last error, so the sink can say why it failed.

use std::fmt::Write as _;
use std::sync::Mutex;
use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::layer::{Context, Layer, SubscriberExt};

static LAST_ERROR: Mutex<Option<String>> = Mutex::new(None);

/// Whether rerun's events are no longer shown (see [`silence`]); held while one is printed.
static SILENT: Mutex<bool> = Mutex::new(false);

/// Shows no more of rerun's events from now on: once the program has said why it stops, that
/// is the last line. (A failed file writer still reports, from its own thread, that it could not
/// finish the file, and could otherwise do so after odolab's error.) When this returns, no event
/// is being printed.
pub fn silence() {
    if let Ok(mut silent) = SILENT.lock() {
        *silent = true;
    }
}

/// Installs the forwarding for the whole process (once; later calls do nothing).
pub fn install() {
    let subscriber = tracing_subscriber::registry().with(Forward);
    let _ = tracing::subscriber::set_global_default(subscriber);
}

/// The last error rerun reported, if any.
pub fn last_error() -> Option<String> {
    LAST_ERROR.lock().ok().and_then(|e| e.clone())
}

struct Forward;

impl<S: Subscriber> Layer<S> for Forward {
    fn enabled(&self, metadata: &tracing::Metadata<'_>, _: Context<'_, S>) -> bool {
        *metadata.level() <= Level::WARN
    }

    fn on_event(&self, event: &Event<'_>, _: Context<'_, S>) {
        // Only warnings and errors get here (`enabled` above).
        let level = *event.metadata().level();
        let mut text = Text::default();
        event.record(&mut text);
        let word = if level == Level::ERROR {
            "error"
        } else {
            "warning"
        };
        if let Ok(silent) = SILENT.lock()
            && !*silent
        {
            crate::terminal::say(&format!("odolab: rerun {word}: {}", text.0));
        }
        if level == Level::ERROR
            && let Ok(mut last) = LAST_ERROR.lock()
        {
            *last = Some(text.0);
        }
    }
}

/// An event's message followed by its other fields (`key=value`).
#[derive(Default)]
struct Text(String);

impl Visit for Text {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            let fields = std::mem::take(&mut self.0);
            let _ = write!(self.0, "{value:?}{fields}");
        } else {
            let _ = write!(self.0, " {}={value:?}", field.name());
        }
    }
}
