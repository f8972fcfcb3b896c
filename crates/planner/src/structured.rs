//! How a JSON answer is asked for: the structured-output forms OpenAI-compatible servers
//! take, from the strictest to the plainest, and the order they are tried in.
//!
//! What the servers take, as their code says:
//! - llama.cpp's `llama-server` (`tools/server/server-common.cpp`): `json_schema` (it
//!   reads `json_schema.schema`) and `json_object` with a `schema`;
//! - llama-cpp-python (`llama_cpp/llama_types.py`, `ChatCompletionRequestResponseFormat`):
//!   `type: Literal["text", "json_object"]` with an optional `schema`; a `json_schema`
//!   fails pydantic's check, which its `RouteErrorHandler` turns into an HTTP 500;
//! - Ollama (`openai/openai.go`, since 0.5.0): `json_schema` (its schema becomes the
//!   `format`); `json_object` is plain JSON mode, its schema ignored;
//! - vLLM (`vllm/entrypoints/openai/protocol.py`, `ResponseFormat`): `text`,
//!   `json_object` and `json_schema`.

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// How the JSON answer's schema is sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JsonMode {
    /// Ask the server (`GET /models`) and pick the form it takes, falling back to the
    /// next form when it refuses one; the choice is remembered per server and model.
    #[default]
    Auto,
    /// OpenAI strict mode: `{"type": "json_schema", "json_schema": {...}}`.
    JsonSchema,
    /// `{"type": "json_object", "schema": {...}}` (llama.cpp servers, llama-cpp-python).
    JsonObject,
    /// No `response_format`: the schema goes in the prompt, for servers that take none.
    Prompt,
}

impl JsonMode {
    /// Every mode, as the command line and config spell them.
    pub const NAMES: [&'static str; 4] = ["auto", "json_schema", "json_object", "prompt"];

    /// The name the command line and config use.
    pub fn name(self) -> &'static str {
        match self {
            JsonMode::Auto => "auto",
            JsonMode::JsonSchema => "json_schema",
            JsonMode::JsonObject => "json_object",
            JsonMode::Prompt => "prompt",
        }
    }

    /// What the form is, in words, for messages.
    pub fn describe(self) -> &'static str {
        match self {
            JsonMode::Auto => "discovered per server",
            JsonMode::JsonSchema => "response_format json_schema",
            JsonMode::JsonObject => "response_format json_object with the schema",
            JsonMode::Prompt => "no response_format, the schema in the prompt",
        }
    }

    /// The form to try when a server refuses this one.
    ///
    /// ```
    /// use deligrasp_planner::JsonMode;
    /// assert_eq!(JsonMode::JsonSchema.fallback(), Some(JsonMode::JsonObject));
    /// assert_eq!(JsonMode::Prompt.fallback(), None);
    /// ```
    pub fn fallback(self) -> Option<JsonMode> {
        match self {
            JsonMode::Auto | JsonMode::JsonSchema => Some(JsonMode::JsonObject),
            JsonMode::JsonObject => Some(JsonMode::Prompt),
            JsonMode::Prompt => None,
        }
    }

    /// The `response_format` object (`None` for [`JsonMode::Prompt`]; `Auto` is
    /// resolved before anything is sent, and sends json_schema if it is not).
    pub fn response_format(self) -> Option<Value> {
        match self {
            JsonMode::Auto | JsonMode::JsonSchema => Some(crate::response_format_json_schema()),
            JsonMode::JsonObject => Some(serde_json::json!({
                "type": "json_object",
                "schema": crate::plan_json_schema(),
            })),
            JsonMode::Prompt => None,
        }
    }

    /// What the prompt gains in this form: the schema itself when no `response_format`
    /// carries it.
    pub fn prompt_suffix(self) -> String {
        match self {
            JsonMode::Prompt => format!(
                "\nThe JSON object must follow this JSON Schema:\n{}\n",
                crate::plan_json_schema()
            ),
            _ => String::new(),
        }
    }
}

impl std::str::FromStr for JsonMode {
    type Err = String;

    /// `auto`, `json_schema`, `json_object` or `prompt` (also `text`, `none`).
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim().to_lowercase().replace('-', "_").as_str() {
            "auto" => Ok(JsonMode::Auto),
            "json_schema" => Ok(JsonMode::JsonSchema),
            "json_object" => Ok(JsonMode::JsonObject),
            "prompt" | "text" | "none" => Ok(JsonMode::Prompt),
            other => Err(format!(
                "unknown JSON mode {other:?}: expected {}",
                JsonMode::NAMES.join(", ")
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_form_falls_back_to_a_plainer_one_and_names_parse_back() {
        let mut mode = JsonMode::JsonSchema;
        let mut tried = vec![mode];
        while let Some(next) = mode.fallback() {
            tried.push(next);
            mode = next;
        }
        assert_eq!(
            tried,
            [JsonMode::JsonSchema, JsonMode::JsonObject, JsonMode::Prompt]
        );
        for name in JsonMode::NAMES {
            assert_eq!(name.parse::<JsonMode>().unwrap().name(), name);
        }
        assert!(JsonMode::Prompt.response_format().is_none());
        assert!(JsonMode::Prompt.prompt_suffix().contains("\"mass_g\""));
        let rf = JsonMode::JsonObject.response_format().unwrap();
        assert_eq!(rf["type"], "json_object");
        assert!(rf["schema"]["properties"]["dx_mm"].is_object());
    }
}
