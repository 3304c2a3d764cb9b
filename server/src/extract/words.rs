//! A refused body's field errors in the house's words: what the field accepts and what it got,
//! never serde's names for its types (`u32`, `untagged enum Seeds`, `a sequence`).

use serde_json::Value;

/// What an untagged enum of the definition accepts, by the name serde gives it.
const UNTAGGED: [(&str, &str); 3] = [
    ("Seeds", "a number of seeds (a whole number, 1 or more) or an array of distinct seeds, each 1 or more"),
    ("ObjectRef", "a ball's id (O1 to O4) or a ball {\"id\", \"mass_kg\", \"radius_m\", …}"),
    ("OneOrMany", "one value or an array of them"),
];

/// `message` (serde's, for the value at `field` of `body`) said as what the field accepts and
/// what it got. A message that is not one of serde's is returned as it is.
pub fn house_words(message: &str, got: Option<&Value>) -> String {
    let message = message.split(" at line ").next().unwrap_or(message);
    if let Some(rest) = message.strip_prefix("invalid type: ").or_else(|| message.strip_prefix("invalid value: ")) {
        if let Some((unexpected, expected)) = rest.split_once(", expected ") {
            return format!("must be {}, not {}", accepts(expected), value_said(unexpected));
        }
    }
    if let Some(name) = message.strip_prefix("data did not match any variant of untagged enum ") {
        let accepted = UNTAGGED.iter().find(|(n, _)| *n == name).map_or("one of the forms api.yaml gives for it", |(_, a)| a);
        return match got {
            Some(v) => format!("must be {accepted}, not {}", json_said(v)),
            None => format!("must be {accepted}"),
        };
    }
    if let Some(rest) = message.strip_prefix("unknown variant ") {
        if let Some((variant, expected)) = rest.split_once(", expected ") {
            return format!("must be {}, not \"{}\"", one_of(expected), variant.trim_matches('`'));
        }
    }
    if let Some(rest) = message.strip_prefix("unknown field ") {
        if let Some((_, expected)) = rest.split_once(", expected ") {
            return format!("is not a field here; the fields are {}", one_of(expected).trim_start_matches("one of "));
        }
        return "is not a field here".to_string();
    }
    if let Some(rest) = message.strip_prefix("invalid length ") {
        if let Some((length, expected)) = rest.split_once(", expected ") {
            return format!("must be {}, not {length} items", accepts(expected));
        }
    }
    message.to_string()
}

/// serde's `expected` (a Rust type or its description) as what a JSON value must be.
fn accepts(expected: &str) -> String {
    let whole = |max: u128| format!("a whole number from 0 to {max}");
    match expected {
        "u8" => whole(u8::MAX.into()),
        "u16" => whole(u16::MAX.into()),
        "u32" => whole(u32::MAX.into()),
        "u64" | "usize" => "a whole number, 0 or more".to_string(),
        "i8" | "i16" | "i32" | "i64" | "isize" => "a whole number".to_string(),
        "f32" | "f64" => "a number".to_string(),
        "a string" | "a borrowed string" | "a character" | "a char" => "a string".to_string(),
        "a boolean" => "true or false".to_string(),
        "a sequence" => "an array".to_string(),
        "unit" => "null".to_string(),
        e if e.starts_with("struct ") || e.starts_with("a map") => "an object".to_string(),
        e if e.starts_with("tuple of ") => format!("an array of {}", e.trim_start_matches("tuple of ").replace("elements", "items")),
        e if e.starts_with("an array of length ") => format!("an array of {} items", e.trim_start_matches("an array of length ")),
        e if e.starts_with("variant identifier") || e.starts_with("enum ") => "one of the values api.yaml lists for it".to_string(),
        e => e.to_string(),
    }
}

/// serde's `unexpected` (`integer \`-6\``, `string "many"`, `sequence`) as the value it was.
fn value_said(unexpected: &str) -> String {
    let quoted = |s: &str| s.trim_matches('`').to_string();
    if let Some(v) = unexpected.strip_prefix("integer ").or_else(|| unexpected.strip_prefix("floating point ")) {
        return quoted(v);
    }
    if let Some(v) = unexpected.strip_prefix("boolean ") {
        return quoted(v);
    }
    if let Some(v) = unexpected.strip_prefix("string ") {
        return format!("the string {v}");
    }
    match unexpected {
        "sequence" => "an array".to_string(),
        "map" => "an object".to_string(),
        "unit value" | "null" => "null".to_string(),
        other => other.to_string(),
    }
}

/// A value of the body as the error quotes it (short).
fn json_said(v: &Value) -> String {
    match v {
        Value::Array(_) => "an array".to_string(),
        Value::Object(_) => "an object".to_string(),
        Value::String(s) if s.chars().count() > 40 => format!("the string \"{}…\"", s.chars().take(40).collect::<String>()),
        Value::String(s) => format!("the string \"{s}\""),
        other => other.to_string(),
    }
}

/// serde's list of names (`one of \`a\`, \`b\``, or `\`a\``) as words.
fn one_of(expected: &str) -> String {
    let names: Vec<&str> = expected.trim_start_matches("one of ").split(", ").map(|n| n.trim_matches('`')).collect();
    match names.as_slice() {
        [one] => format!("\"{one}\""),
        many => format!("one of {}", many.join(", ")),
    }
}

/// The value at `path` (serde_path_to_error's: `a.b[2].c`) of `body`, if there is one.
pub fn value_at<'a>(body: &'a Value, path: &str) -> Option<&'a Value> {
    let mut here = body;
    for segment in segments(path) {
        here = match segment {
            Segment::Key(key) => here.get(key)?,
            Segment::Index(i) => here.get(i)?,
        };
    }
    Some(here)
}

/// Removes the value at the deepest object key of `path` (or the array holding the element
/// `path` names, by its key), so that reading the body again goes on to its other fields.
/// Returns the path of what it removed (`curricula` for `curricula[1]`); None when `path`
/// names no such key.
pub fn remove_at(body: &mut Value, path: &str) -> Option<String> {
    let segments: Vec<Segment> = segments(path).collect();
    let last_key = segments.iter().rposition(|s| matches!(s, Segment::Key(_)))?;
    let mut here = &mut *body;
    let mut removed = String::new();
    for segment in &segments[..last_key] {
        here = match segment {
            Segment::Key(key) => {
                removed += &if removed.is_empty() { key.to_string() } else { format!(".{key}") };
                here.get_mut(*key)?
            }
            Segment::Index(i) => {
                removed += &format!("[{i}]");
                here.get_mut(*i)?
            }
        };
    }
    let Segment::Key(key) = segments[last_key] else { return None };
    here.as_object_mut()?.remove(key)?;
    Some(if removed.is_empty() { key.to_string() } else { format!("{removed}.{key}") })
}

/// `path` less its last segment (`a.b[2]` for `a.b[2].c`, `a.b` for `a.b[2]`); None at the top.
pub fn parent_of(path: &str) -> Option<&str> {
    let cut = path.rfind(['.', '['])?;
    Some(&path[..cut])
}

enum Segment<'a> {
    Key(&'a str),
    Index(usize),
}

fn segments(path: &str) -> impl Iterator<Item = Segment<'_>> {
    path.split('.').filter(|p| !p.is_empty() && *p != "?").flat_map(|part| {
        let (key, indices) = part.split_once('[').map_or((part, ""), |(k, rest)| (k, rest));
        let key = (!key.is_empty()).then_some(Segment::Key(key));
        let indices = indices.split('[').filter_map(|i| i.trim_end_matches(']').parse().ok()).map(Segment::Index);
        key.into_iter().chain(indices.collect::<Vec<_>>())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn serdes_messages_become_what_the_field_accepts_and_what_it_got() {
        assert_eq!(house_words("invalid value: integer `-6`, expected u32", None), "must be a whole number from 0 to 4294967295, not -6");
        assert_eq!(
            house_words("invalid type: string \"many\", expected u32", None),
            "must be a whole number from 0 to 4294967295, not the string \"many\""
        );
        assert_eq!(house_words("invalid type: floating point `1.5`, expected u64", None), "must be a whole number, 0 or more, not 1.5");
        assert_eq!(house_words("invalid type: sequence, expected a string", None), "must be a string, not an array");
        assert_eq!(house_words("invalid type: map, expected f64", None), "must be a number, not an object");
        assert_eq!(house_words("invalid type: integer `3`, expected a sequence", None), "must be an array, not 3");
        assert_eq!(house_words("invalid type: boolean `true`, expected struct Curriculum", None), "must be an object, not true");
        assert_eq!(
            house_words("data did not match any variant of untagged enum Seeds", Some(&json!(-2))),
            "must be a number of seeds (a whole number, 1 or more) or an array of distinct seeds, each 1 or more, not -2"
        );
        assert_eq!(
            house_words("unknown variant `C9`, expected one of `constant`, `linear`, `piecewise`", None),
            "must be one of constant, linear, piecewise, not \"C9\""
        );
        assert_eq!(house_words("unknown field `foo`, expected one of `name`, `seeds`", None), "is not a field here; the fields are name, seeds");
        assert_eq!(house_words("invalid length 3, expected an array of length 2", None), "must be an array of 2 items, not 3 items");
        assert_eq!(
            house_words("invalid type: string \"x\", expected u32 at line 1 column 20", None),
            "must be a whole number from 0 to 4294967295, not the string \"x\""
        );
        // The house's own messages pass through.
        assert_eq!(house_words("unknown curriculum \"C9\"", None), "unknown curriculum \"C9\"");
    }

    #[test]
    fn paths_find_and_remove_the_values_they_name() {
        let mut body = json!({"seeds": -2, "curricula": [{"id": "x", "phases": [{"c_l": "a"}]}], "episodes": 5});
        assert_eq!(value_at(&body, "seeds"), Some(&json!(-2)));
        assert_eq!(value_at(&body, "curricula[0].phases[0].c_l"), Some(&json!("a")));
        assert_eq!(value_at(&body, "curricula[3]"), None);
        assert_eq!(remove_at(&mut body, "curricula[0].phases[0].c_l").as_deref(), Some("curricula[0].phases[0].c_l"));
        assert_eq!(body["curricula"][0]["phases"][0], json!({}));
        assert_eq!(remove_at(&mut body, "curricula[0]").as_deref(), Some("curricula"), "an element is removed by its array's key");
        assert!(body.get("curricula").is_none());
        assert_eq!(remove_at(&mut body, "seeds").as_deref(), Some("seeds"));
        assert_eq!(remove_at(&mut body, "seeds"), None);
        assert_eq!(remove_at(&mut body, "."), None);
        assert_eq!(body, json!({"episodes": 5}));
        assert_eq!(parent_of("curricula[0].phases[0].episodes"), Some("curricula[0].phases[0]"));
        assert_eq!(parent_of("curricula[0]"), Some("curricula"));
        assert_eq!(parent_of("seeds"), None);
    }
}
