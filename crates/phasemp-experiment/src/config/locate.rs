//! Where in a config's text a key stands, and the key at a place:
//! file:line:column and dotted keys for errors.

use super::MAX_SAMPLES;

/// The dotted key whose value holds byte `offset` of `source` (the table
/// holding it, for an offset on a key), if the text parses as TOML.
pub(super) fn key_at(source: &str, offset: usize) -> Option<String> {
    let doc = toml::de::DeTable::parse(source).ok()?;
    key_in(doc.get_ref(), offset, &[])
}

fn key_in(table: &toml::de::DeTable, offset: usize, prefix: &[String]) -> Option<String> {
    for (k, v) in table.iter() {
        let mut path = prefix.to_vec();
        if k.span().contains(&offset) {
            return (!prefix.is_empty()).then(|| prefix.join("."));
        }
        path.push(k.get_ref().to_string());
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
            return Some(path.join("."));
        }
    }
    None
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

/// Serde's Rust type names in words.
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
