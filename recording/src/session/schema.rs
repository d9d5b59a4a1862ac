//! The JSON Schema of a channel, derived from the encoding itself: the JSON
//! of a default message, walked. A field added to a message is in its schema
//! with no second list to keep in step.

use serde_json::{Map, Value, json};

/// The JSON Schema (draft 2020-12) of messages shaped like `example`, titled
/// `title`. Integers are `integer`; floats are `number` or `null` (NaN).
pub fn schema_of(title: &str, example: &Value) -> Value {
    let mut schema = shape(example);
    if let Value::Object(map) = &mut schema {
        map.insert(
            "$schema".into(),
            json!("https://json-schema.org/draft/2020-12/schema"),
        );
        map.insert("title".into(), json!(title));
    }
    schema
}

fn shape(value: &Value) -> Value {
    match value {
        Value::Number(n) if n.is_f64() => json!({ "type": ["number", "null"] }),
        Value::Number(_) => json!({ "type": "integer" }),
        Value::Bool(_) => json!({ "type": "boolean" }),
        Value::String(_) => json!({ "type": "string" }),
        Value::Null => json!({}),
        Value::Array(items) => {
            let item = items.first().map(shape).unwrap_or_else(|| json!({}));
            json!({ "type": "array", "items": item, "minItems": items.len(), "maxItems": items.len() })
        }
        Value::Object(fields) => {
            let properties: Map<String, Value> =
                fields.iter().map(|(k, v)| (k.clone(), shape(v))).collect();
            let required: Vec<&String> = fields.keys().collect();
            json!({ "type": "object", "properties": properties, "required": required })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_may_be_null_integers_may_not_and_arrays_keep_their_length() {
        let s = schema_of("t", &json!({ "a": 1.5, "n": 3, "xs": [0.0, 0.0] }));
        assert_eq!(s["title"], "t");
        assert_eq!(s["properties"]["a"]["type"], json!(["number", "null"]));
        assert_eq!(s["properties"]["n"]["type"], "integer");
        assert_eq!(s["properties"]["xs"]["maxItems"], 2);
        assert_eq!(s["required"].as_array().map(Vec::len), Some(3));
    }
}
