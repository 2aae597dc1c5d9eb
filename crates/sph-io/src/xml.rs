//! XML reading and escaping through `quick-xml`: a document as the flat list of tokens that the
//! VTK readers walk (start/end tags with their attributes and lines, character data), and the
//! escaping of names written into attributes.

use quick_xml::escape::resolve_predefined_entity;
use quick_xml::events::{BytesStart, Event};
use quick_xml::{Reader, XmlVersion};
use std::borrow::Cow;

/// One token of the document.
#[derive(Debug)]
pub(crate) enum Token<'a> {
    /// `<name a="v" …>` or `<name … />`.
    Start {
        name: String,
        attrs: Vec<(String, String)>,
        self_closing: bool,
        line: usize,
    },
    /// `</name>`.
    End { name: String, line: usize },
    /// Character data between tags, entities resolved.
    Text(Cow<'a, str>),
}

/// One-based line numbers of byte offsets, for offsets given in increasing order.
struct Lines<'a> {
    doc: &'a str,
    pos: usize,
    line: usize,
}

impl Lines<'_> {
    fn at(&mut self, offset: u64) -> usize {
        let offset = (offset as usize).min(self.doc.len());
        if offset > self.pos {
            self.line += self.doc.as_bytes()[self.pos..offset]
                .iter()
                .filter(|b| **b == b'\n')
                .count();
            self.pos = offset;
        }
        self.line
    }
}

fn start_token(
    e: &BytesStart<'_>,
    self_closing: bool,
    line: usize,
) -> Result<Token<'static>, String> {
    let name = e.name().as_ref().to_string();
    let mut attrs = Vec::new();
    for a in e.attributes() {
        let a = a.map_err(|err| format!("bad attribute in <{name}>: {err}"))?;
        let key = a.key.as_ref().to_string();
        let value = a
            .normalized_value(XmlVersion::Implicit1_0)
            .map_err(|err| format!("attribute `{key}` of <{name}>: {err}"))?
            .into_owned();
        attrs.push((key, value));
    }
    Ok(Token::Start {
        name,
        attrs,
        self_closing,
        line,
    })
}

/// Tokenize `doc` with quick-xml (end tags must match their start tags); errors carry the
/// one-based line.
pub(crate) fn tokenize(doc: &str) -> Result<Vec<Token<'_>>, (usize, String)> {
    let mut reader = Reader::from_str(doc);
    let mut lines = Lines {
        doc,
        pos: 0,
        line: 1,
    };
    let mut tokens = Vec::new();
    loop {
        let start = reader.buffer_position();
        let event = match reader.read_event() {
            Ok(e) => e,
            Err(e) => return Err((lines.at(reader.error_position()), e.to_string())),
        };
        let line = lines.at(start);
        match event {
            Event::Start(e) => tokens.push(start_token(&e, false, line).map_err(|m| (line, m))?),
            Event::Empty(e) => tokens.push(start_token(&e, true, line).map_err(|m| (line, m))?),
            Event::End(e) => tokens.push(Token::End {
                name: e.name().as_ref().to_string(),
                line,
            }),
            Event::Text(t) => tokens.push(Token::Text(t.xml10_content())),
            Event::CData(t) => tokens.push(Token::Text(t.xml10_content())),
            Event::GeneralRef(r) => {
                let text = match r.resolve_char_ref() {
                    Ok(Some(c)) => c.to_string(),
                    Ok(None) => resolve_predefined_entity(&r)
                        .ok_or_else(|| (line, format!("unknown entity &{};", &*r)))?
                        .to_string(),
                    Err(e) => return Err((line, e.to_string())),
                };
                tokens.push(Token::Text(Cow::Owned(text)));
            }
            Event::Comment(_) | Event::Decl(_) | Event::PI(_) | Event::DocType(_) => {}
            Event::Eof => return Ok(tokens),
        }
    }
}

/// Escape text for use in an attribute value or element content (the five predefined
/// entities).
pub(crate) fn escape(s: &str) -> Cow<'_, str> {
    quick_xml::escape::escape(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_lines_and_entities() {
        let doc = "<?xml version=\"1.0\"?>\n<!-- c -->\n<A k=\"a&amp;b\">x &lt; y\n<B/></A>";
        let t = tokenize(doc).unwrap();
        match t.iter().find(|t| matches!(t, Token::Start { .. })).unwrap() {
            Token::Start {
                name, attrs, line, ..
            } => {
                assert_eq!((name.as_str(), *line), ("A", 3));
                assert_eq!(attrs, &[("k".to_string(), "a&b".to_string())]);
            }
            other => panic!("{other:?}"),
        }
        let text: String = t
            .iter()
            .filter_map(|t| match t {
                Token::Text(s) => Some(s.as_ref()),
                _ => None,
            })
            .collect();
        assert_eq!(text, "\n\nx < y\n");
        assert!(
            matches!(&t[t.len() - 2], Token::Start { name, self_closing: true, line: 4, .. } if name == "B")
        );
        assert!(matches!(t.last(), Some(Token::End { name, .. }) if name == "A"));
        // a mismatched end tag is an error with its line
        let err = tokenize("<A>\n\n</B>").unwrap_err();
        assert_eq!(err.0, 3, "{err:?}");
        assert_eq!(escape("a<\"&'>"), "a&lt;&quot;&amp;&apos;&gt;");
    }
}
