//! Where in a config's text a key stands, and the key at a place:
//! file:line:column and dotted keys for errors.

use super::MAX_SAMPLES;

/// The dotted key whose value holds byte `offset` of `source` (the table
/// holding it, for an offset on a key), if the text parses as TOML.
pub(super) fn key_at(source: &str, offset: usize) -> Option<String> {
    let doc = toml::de::DeTable::parse(source).ok()?;
    key_in(doc.get_ref(), offset, &[]).map(|at| at.holder)
}

/// The dotted key that byte `offset` of `source` is on: the key itself for
/// an offset on a key's name, the key whose value holds it otherwise.
pub(super) fn key_named_at(source: &str, offset: usize) -> Option<String> {
    let doc = toml::de::DeTable::parse(source).ok()?;
    key_in(doc.get_ref(), offset, &[]).map(|at| at.named.unwrap_or(at.holder))
}

/// Where an offset is: the key whose value holds it (the table, for an
/// offset on a key's name) and, on a name, that key.
struct At {
    holder: String,
    named: Option<String>,
}

fn key_in(table: &toml::de::DeTable, offset: usize, prefix: &[String]) -> Option<At> {
    for (k, v) in table.iter() {
        let mut path = prefix.to_vec();
        path.push(k.get_ref().to_string());
        if k.span().contains(&offset) {
            return (!prefix.is_empty())
                .then(|| At { holder: prefix.join("."), named: Some(path.join(".")) });
        }
        if let toml::de::DeValue::Table(t) = v.get_ref()
            && let Some(found) = key_in(t, offset, &path)
        {
            return Some(found);
        }
        if let toml::de::DeValue::Array(items) = v.get_ref() {
            for (i, item) in items.iter().enumerate() {
                let mut indexed = prefix.to_vec();
                indexed.push(format!("{}[{}]", k.get_ref(), i + 1));
                if let toml::de::DeValue::Table(t) = item.get_ref()
                    && let Some(found) = key_in(t, offset, &indexed)
                {
                    return Some(found);
                }
            }
        }
        if v.span().contains(&offset) {
            return Some(At { holder: path.join("."), named: None });
        }
    }
    None
}

/// The value at dotted `key` (`name[i]` the i-th table, from 1, of an
/// array of tables) in the parsed `doc`.
pub(super) fn value_at<'a, 'i>(
    doc: &'a toml::de::DeTable<'i>,
    key: &str,
) -> Option<&'a toml::Spanned<toml::de::DeValue<'i>>> {
    let mut table = doc;
    let mut parts = key.split('.').peekable();
    while let Some(part) = parts.next() {
        let (name, index) = match part.strip_suffix(']').and_then(|p| p.split_once('[')) {
            Some((name, i)) => (name, Some(i.parse::<usize>().ok()?.checked_sub(1)?)),
            None => (part, None),
        };
        let (_, mut value) = table.iter().find(|(k, _)| k.get_ref().as_ref() == name)?;
        if let (Some(i), toml::de::DeValue::Array(items)) = (index, value.get_ref()) {
            value = items.get(i)?;
        }
        if parts.peek().is_none() {
            return Some(value);
        }
        match value.get_ref() {
            toml::de::DeValue::Table(t) => table = t,
            _ => return None,
        }
    }
    None
}

/// The error of deserializing the value at dotted `key` of `source` as a
/// `T`, with the byte span it is about, if the text parses, has the key
/// and does not deserialize.
pub(super) fn error_of<T: serde::de::DeserializeOwned>(source: &str, key: &str) -> Option<toml::de::Error> {
    let doc = toml::de::DeTable::parse(source).ok()?;
    let value = value_at(doc.get_ref(), key)?.clone();
    T::deserialize(toml::de::ValueDeserializer::from(value)).err()
}

/// The dotted key of a key/value line of a text that does not parse as
/// TOML, if byte `span` of `source` is within the key before its `=`:
/// the table of the header above it and the key as written.
pub(super) fn key_written_at(source: &str, span: &std::ops::Range<usize>) -> Option<String> {
    let line_start = source.get(..span.start)?.rfind('\n').map_or(0, |i| i + 1);
    let line = source.get(line_start..)?.lines().next()?;
    let (name, _) = line.split_once('=')?;
    if span.end > line_start + name.len() {
        return None;
    }
    let name = name.trim().trim_matches('"');
    (!name.is_empty() && !name.starts_with('['))
        .then(|| table_above(source, line_start).map_or(name.to_string(), |t| format!("{t}.{name}")))
}

/// The table whose header is the last one before byte `offset` of
/// `source` (`target` for `[[target]]`), if any.
pub(super) fn table_above(source: &str, offset: usize) -> Option<String> {
    let before = source.get(..offset)?;
    before.lines().rev().find_map(|line| {
        let line = line.trim();
        let name = line.strip_prefix('[')?.trim_start_matches('[');
        let name = name.split(']').next()?.trim();
        (!name.is_empty()).then(|| name.to_string())
    })
}

/// What the integer keys whose bounds are not just `>= 0` accept, in the
/// words of their checks.
pub(super) fn integer_range(key: &str) -> Option<String> {
    // `target[2].joint` has the bounds of `target.joint`.
    let key = match key.split_once("].") {
        Some((table, field)) if table.starts_with("target[") => format!("target.{field}"),
        _ => key.to_string(),
    };
    Some(match key.as_str() {
        "target.joint" => "a 1-based joint number (1 = the first joint)".into(),
        "target.crossing" => "which crossing of the position is meant, from 1 (the first)".into(),
        "shape.functions" => "an integer from 2 to 100".into(),
        "plan.grid" => "an integer from 3 to 1000000".into(),
        "demonstration.resample" => "an integer from 2 to 1000000".into(),
        "primitive.n" | "phase.t_min" => "an integer >= 2".into(),
        "phase.m" => "an integer >= 1".into(),
        "optimizer.samples" => format!("an integer from 1 to {MAX_SAMPLES}"),
        "optimizer.iterations" => "an integer from 0 to 1000000".into(),
        _ => return None,
    })
}

/// Serde's Rust type names in words.
pub(super) fn plain_types(message: &str) -> String {
    let mut m = message.to_string();
    for (rust, plain) in [
        ("expected usize", "expected an integer >= 0"),
        ("expected u64", "expected an integer >= 0"),
        ("expected f64", "expected a number"),
        ("expected a sequence", "expected an array"),
        ("expected a map", "expected a table"),
    ] {
        m = m.replace(rust, plain);
    }
    m
}

/// 1-based line and column (in characters) of byte `offset` in `text`.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}
