//! A small XML tokenizer, enough to read back the VTK files this crate writes (and similar
//! files written by VTK itself): start/end tags with attributes, text, comments and the prolog.
//! Not a general XML parser: no DTDs, CDATA or entities beyond the five predefined ones.

use std::ops::Range;

/// One token of the document.
#[derive(Debug)]
pub(crate) enum Token<'a> {
    /// `<name a="v" …>` or `<name … />`.
    Start {
        name: &'a str,
        attrs: Vec<(&'a str, String)>,
        self_closing: bool,
        line: usize,
    },
    /// `</name>`.
    End { name: &'a str, line: usize },
    /// Character data between tags (byte range into the document).
    Text(Range<usize>),
}

/// Tokenize `doc`; errors carry the one-based line.
pub(crate) fn tokenize(doc: &str) -> Result<Vec<Token<'_>>, (usize, String)> {
    let bytes = doc.as_bytes();
    let mut tokens = Vec::new();
    let mut i = 0;
    let mut line = 1;
    let count_lines = |s: &str| s.bytes().filter(|b| *b == b'\n').count();
    while i < bytes.len() {
        if bytes[i] != b'<' {
            let end = doc[i..].find('<').map_or(bytes.len(), |k| i + k);
            tokens.push(Token::Text(i..end));
            line += count_lines(&doc[i..end]);
            i = end;
            continue;
        }
        let start_line = line;
        let rest = &doc[i..];
        let close = if rest.starts_with("<!--") {
            rest.find("-->").map(|k| k + 3)
        } else if rest.starts_with("<?") {
            rest.find("?>").map(|k| k + 2)
        } else {
            rest.find('>').map(|k| k + 1)
        };
        let Some(len) = close else {
            return Err((start_line, "unterminated tag".into()));
        };
        let tag = &rest[..len];
        line += count_lines(tag);
        i += len;
        if tag.starts_with("<!") || tag.starts_with("<?") {
            continue;
        }
        if let Some(name) = tag.strip_prefix("</") {
            let name = name.trim_end_matches('>').trim();
            tokens.push(Token::End {
                name,
                line: start_line,
            });
            continue;
        }
        let inner = &tag[1..tag.len() - 1];
        let (inner, self_closing) = match inner.strip_suffix('/') {
            Some(s) => (s, true),
            None => (inner, false),
        };
        let name_end = inner
            .find(|c: char| c.is_ascii_whitespace())
            .unwrap_or(inner.len());
        let name = &inner[..name_end];
        if name.is_empty() {
            return Err((start_line, "tag without a name".into()));
        }
        let attrs = parse_attrs(&inner[name_end..]).map_err(|m| (start_line, m))?;
        tokens.push(Token::Start {
            name,
            attrs,
            self_closing,
            line: start_line,
        });
    }
    Ok(tokens)
}

fn parse_attrs(mut s: &str) -> Result<Vec<(&str, String)>, String> {
    let mut attrs = Vec::new();
    loop {
        s = s.trim_start();
        if s.is_empty() {
            return Ok(attrs);
        }
        let eq = s
            .find('=')
            .ok_or_else(|| format!("attribute without value near {:?}", short(s)))?;
        let key = s[..eq].trim();
        let after = s[eq + 1..].trim_start();
        let quote = after
            .chars()
            .next()
            .filter(|c| *c == '"' || *c == '\'')
            .ok_or_else(|| format!("attribute `{key}` value is not quoted"))?;
        let body = &after[1..];
        let end = body
            .find(quote)
            .ok_or_else(|| format!("attribute `{key}` value is not terminated"))?;
        attrs.push((key, unescape(&body[..end])));
        s = &body[end + 1..];
    }
}

fn short(s: &str) -> &str {
    let end = s.char_indices().nth(20).map_or(s.len(), |(k, _)| k);
    &s[..end]
}

/// Escape text for use in an attribute value or element content.
pub(crate) fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// Undo [`escape`] (the five predefined entities).
pub(crate) fn unescape(s: &str) -> String {
    if !s.contains('&') {
        return s.to_string();
    }
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}
