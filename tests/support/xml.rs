//! A strict reader of the XML the SVG plots are made of, shared by the
//! tests that look inside plots (`tests/report.rs`, `tests/identify_figures.rs`).

/// One element of an SVG: its name, attributes and text.
#[derive(Debug)]
pub struct Element {
    pub name: String,
    pub attrs: Vec<(String, String)>,
    pub text: String,
}

impl Element {
    pub fn attr(&self, key: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }
}

/// Parses the XML the plots are made of (declaration, comments, elements,
/// quoted attributes, the five entities), asserting it is well formed: every
/// tag closes in order, one root, no stray `<`, `>` or `&`.
pub fn parse_xml(doc: &str) -> Vec<Element> {
    let unescape = |s: &str| -> String {
        let mut out = String::new();
        let mut rest = s;
        while let Some(i) = rest.find('&') {
            out.push_str(&rest[..i]);
            let semi = rest[i..].find(';').expect("'&' without ';'") + i;
            out.push_str(match &rest[i + 1..semi] {
                "amp" => "&",
                "lt" => "<",
                "gt" => ">",
                "quot" => "\"",
                "apos" => "'",
                e => panic!("unknown entity &{e};"),
            });
            rest = &rest[semi + 1..];
        }
        out.push_str(rest);
        out
    };
    let mut elements: Vec<Element> = Vec::new();
    let mut stack: Vec<(String, usize)> = Vec::new();
    let mut rest = doc.trim_start();
    assert!(rest.starts_with("<?xml"), "missing XML declaration");
    rest = &rest[rest.find("?>").expect("unterminated declaration") + 2..];
    loop {
        let lt = rest.find('<');
        let text = &rest[..lt.unwrap_or(rest.len())];
        assert!(!text.contains('>'), "stray '>' in text {text:?}");
        match stack.last() {
            Some(&(_, idx)) => elements[idx].text.push_str(&unescape(text)),
            None => assert!(text.trim().is_empty(), "text outside the root: {text:?}"),
        }
        let Some(lt) = lt else { break };
        rest = &rest[lt + 1..];
        if let Some(comment) = rest.strip_prefix("!--") {
            let end = comment.find("-->").expect("unterminated comment");
            assert!(!comment[..end].contains("--"), "'--' inside a comment");
            rest = &comment[end + 3..];
            continue;
        }
        let gt = rest.find('>').expect("unterminated tag");
        let tag = &rest[..gt];
        rest = &rest[gt + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let (open, _) = stack.pop().expect("closing tag without opening");
            assert_eq!(open, name.trim(), "tags closed out of order");
            continue;
        }
        let self_closing = tag.ends_with('/');
        let tag = tag.trim_end_matches('/');
        let name_end = tag.find(char::is_whitespace).unwrap_or(tag.len());
        let name = tag[..name_end].to_string();
        assert!(!name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric()), "bad tag name {name:?}");
        let mut attrs = Vec::new();
        let mut a = tag[name_end..].trim_start();
        while !a.is_empty() {
            let eq = a.find('=').expect("attribute without value");
            let key = a[..eq].trim().to_string();
            let quote = a[eq + 1..].chars().next().expect("attribute value");
            assert!(quote == '"', "unquoted attribute {key}");
            let body = &a[eq + 2..];
            let end = body.find(quote).expect("unterminated attribute");
            assert!(!body[..end].contains('<'), "'<' in attribute {key}");
            attrs.push((key, unescape(&body[..end])));
            a = body[end + 1..].trim_start();
        }
        if stack.is_empty() {
            assert!(elements.is_empty(), "second root element <{name}>");
        }
        elements.push(Element { name: name.clone(), attrs, text: String::new() });
        if !self_closing {
            stack.push((name, elements.len() - 1));
        }
    }
    assert!(stack.is_empty(), "unclosed tags: {stack:?}");
    elements
}
