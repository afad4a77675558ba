//! The XML file as a small element tree with line numbers (quick-xml events; preCICE's tags
//! such as `data:scalar` use prefixes that no namespace declares, so no namespace processing).

use quick_xml::events::{BytesStart, Event};
use quick_xml::{Reader, XmlVersion};

use super::model::Line;

/// One element: its tag, attributes in file order, children, and the line it starts on.
#[derive(Debug, Clone)]
pub struct Element {
    pub tag: String,
    pub attributes: Vec<(String, String)>,
    pub children: Vec<Element>,
    pub line: Line,
}

impl Element {
    pub fn attribute(&self, name: &str) -> Option<&str> {
        self.attributes.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }
}

/// A syntax error with the line it was found on.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntaxError {
    pub line: Line,
    pub reason: String,
}

fn line_at(text: &str, byte: u64) -> Line {
    let end = (byte as usize).min(text.len());
    Line(1 + text.as_bytes()[..end].iter().filter(|&&b| b == b'\n').count() as u32)
}

fn element(text: &str, start: &BytesStart, at: u64) -> Result<Element, SyntaxError> {
    let line = line_at(text, at);
    let bad = |reason: String| SyntaxError { line, reason };
    let tag = start.name().into_inner().to_string();
    let mut attributes = Vec::new();
    for a in start.attributes() {
        let a = a.map_err(|e| bad(format!("in <{tag}>: {e}")))?;
        let key = a.key.into_inner().to_string();
        let value = a
            .normalized_value(XmlVersion::Implicit1_0)
            .map_err(|e| bad(format!("in <{tag}> attribute '{key}': {e}")))?;
        attributes.push((key, value.into_owned()));
    }
    Ok(Element { tag, attributes, children: Vec::new(), line })
}

/// Parses `text` into its root element.
pub fn parse(text: &str) -> Result<Element, SyntaxError> {
    let mut reader = Reader::from_str(text);
    reader.config_mut().trim_text(true);
    let mut stack: Vec<Element> = Vec::new();
    let mut root = None;
    loop {
        // the event starts at its '<', after any whitespace that the reader skips
        let end_of_last = reader.buffer_position();
        let at = text
            .get(end_of_last as usize..)
            .and_then(|rest| rest.find('<'))
            .map_or(end_of_last, |o| end_of_last + o as u64);
        let event = reader
            .read_event()
            .map_err(|e| SyntaxError { line: line_at(text, reader.error_position()), reason: e.to_string() })?;
        match event {
            Event::Start(start) => stack.push(element(text, &start, at)?),
            Event::Empty(start) => {
                let e = element(text, &start, at)?;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(e),
                    None => root = Some(e),
                }
            }
            Event::End(_) => {
                let Some(done) = stack.pop() else {
                    return Err(SyntaxError {
                        line: line_at(text, at),
                        reason: "closing tag without an opening one".into(),
                    });
                };
                match stack.last_mut() {
                    Some(parent) => parent.children.push(done),
                    None => root = Some(done),
                }
            }
            Event::Text(t) if !stack.is_empty() && !AsRef::<str>::as_ref(&t).trim().is_empty() => {
                let tag = stack.last().map(|e| e.tag.clone()).unwrap_or_default();
                return Err(SyntaxError {
                    line: line_at(text, at),
                    reason: format!("text inside <{tag}>: preCICE configurations have none"),
                });
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if let Some(open) = stack.last() {
        return Err(SyntaxError { line: open.line, reason: format!("<{}> is not closed", open.tag) });
    }
    root.ok_or(SyntaxError { line: Line(1), reason: "no element in the file".into() })
}
