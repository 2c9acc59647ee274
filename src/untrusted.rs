//! Text a peer sent (a simulator's error message, a client's `sim.addLog` text, its `lang`)
//! made safe to print on a terminal: one line, no control or escape sequences, bounded length.
//!
//! A peer's text could otherwise move the cursor, recolour or clear the terminal, or print
//! lines that look like odolab's own ("odolab: saved …") with a newline or a carriage return;
//! and a 20 MiB error text would be printed whole. Every place that prints peer text goes
//! through [`for_terminal`].

/// How many characters of a peer's text are shown by default.
pub const SHOWN_CHARS: usize = 200;

/// `text` as one printable line of at most [`SHOWN_CHARS`] characters (see [`for_terminal_within`]).
pub fn for_terminal(text: &str) -> String {
    for_terminal_within(text, SHOWN_CHARS)
}

/// `text` as one printable line: newlines and carriage returns shown as `\n` and `\r`, tabs
/// as spaces, and every other control or invisible formatting character (C0 and C1 controls
/// such as ESC, DEL, bidirectional overrides, zero-width characters, line separators) as
/// `\u{…}`; cut after `max_chars` characters with a note of how much was left out.
pub fn for_terminal_within(text: &str, max_chars: usize) -> String {
    let mut out = String::with_capacity(text.len().min(max_chars * 2) + 32);
    for (shown, (at, c)) in text.char_indices().enumerate() {
        if shown == max_chars {
            out.push_str(&format!("… ({} more bytes)", text.len() - at));
            break;
        }
        match c {
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push(' '),
            c if is_unsafe(c) => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
            c => out.push(c),
        }
    }
    out
}

/// Characters that do something on a terminal, or hide or reorder what is shown.
fn is_unsafe(c: char) -> bool {
    c.is_control()
        || matches!(c,
            '\u{200b}'..='\u{200f}'   // zero-width spaces and joiners, LTR/RTL marks
            | '\u{2028}' | '\u{2029}' // line and paragraph separators
            | '\u{202a}'..='\u{202e}' // bidirectional embeddings and overrides
            | '\u{2060}'..='\u{2069}' // word joiner, invisible operators, bidi isolates
            | '\u{feff}'              // zero-width no-break space
        )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_and_escape_sequences_become_visible_text_on_one_line() {
        assert_eq!(
            for_terminal("bad\nodolab: saved x.rrd\r\x1b[2Jdone\tok"),
            "bad\\nodolab: saved x.rrd\\r\\u{1b}[2Jdone ok"
        );
        assert_eq!(for_terminal("\u{7f}\u{9b}31m"), "\\u{7f}\\u{9b}31m");
        assert_eq!(
            for_terminal("abc\u{202e}fed\u{200b}"),
            "abc\\u{202e}fed\\u{200b}"
        );
        // Ordinary text, accents and symbols included, is left alone.
        let plain = "object does not exist: /PioneerP3DX/leftMotor (é, °, ✓)";
        assert_eq!(for_terminal(plain), plain);
    }

    #[test]
    fn long_text_is_cut_and_says_how_much_is_left_out() {
        let long = "é".repeat(1000);
        let shown = for_terminal_within(&long, 10);
        assert_eq!(shown, format!("{}… (1980 more bytes)", "é".repeat(10)));
        assert_eq!(
            for_terminal(&"x".repeat(20 << 20)),
            format!("{}… ({} more bytes)", "x".repeat(200), (20 << 20) - 200)
        );
        assert_eq!(for_terminal_within("exactly", 7), "exactly");
    }
}
