//! Why an LLM request gave no answer, and the server's words for it: decoded, redacted
//! (a proxy may echo the API key) and cut to a quotable length.

use serde_json::Value;

/// Why a request gave no answer. Messages never contain the API key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LlmError {
    /// The HTTP client could not be built or the URL is unusable.
    #[error("LLM client: {0}")]
    Setup(String),
    /// The account has no quota left; retrying would not help.
    #[error(
        "LLM server {url}: insufficient quota ({message}); check the account's plan and billing"
    )]
    InsufficientQuota {
        /// The endpoint.
        url: String,
        /// The server's message.
        message: String,
    },
    /// The server refused the request (4xx other than 408/429).
    #[error("LLM server {url} answered HTTP {status}: {message}{hint}")]
    Rejected {
        /// The endpoint.
        url: String,
        /// HTTP status.
        status: u16,
        /// The server's message.
        message: String,
        /// What to do about it.
        hint: &'static str,
    },
    /// Every attempt failed with a retryable error.
    #[error("LLM server {url}: gave up after {attempts} attempts in {elapsed_ms} ms; last error: {last}")]
    GaveUp {
        /// The endpoint.
        url: String,
        /// Attempts made.
        attempts: u32,
        /// Time spent, ms.
        elapsed_ms: u128,
        /// The last error.
        last: String,
    },
    /// The server asked to wait longer than `max_retry_after`.
    #[error("LLM server {url} asks to retry in {wait_ms} ms, longer than the configured limit of {limit_ms} ms")]
    RetryTooLate {
        /// The endpoint.
        url: String,
        /// The requested wait, ms.
        wait_ms: u128,
        /// The limit, ms.
        limit_ms: u128,
    },
    /// The server refused the `response_format` sent (a 400, 422 or 500 whose body
    /// names `response_format` or `json_schema`): another form may work, retrying this
    /// one would not.
    #[error("LLM server {url} refused response_format {form} (HTTP {status}): {message}")]
    FormatRefused {
        /// The endpoint.
        url: String,
        /// HTTP status.
        status: u16,
        /// The form refused (`json_schema`, `json_object`).
        form: String,
        /// The server's message.
        message: String,
    },
    /// HTTP 200 but the body is not a chat completion.
    #[error("LLM server {url} sent a body that is not a chat completion ({message}): {snippet:?}")]
    InvalidBody {
        /// The endpoint.
        url: String,
        /// What is wrong.
        message: String,
        /// The first characters of the body.
        snippet: String,
    },
}

/// Longest body excerpt quoted in an error.
pub(crate) const SNIPPET_CHARS: usize = 200;

pub(crate) fn snippet(s: &str) -> String {
    s.chars().take(SNIPPET_CHARS).collect()
}

/// Server-provided text, decoded, with any secret redacted (a proxy may echo the key).
pub(crate) fn redacted(s: &str) -> String {
    deligrasp_core::secret::redact(s).into_owned()
}

/// The first characters of a body that could not be decoded, redacted: redacted before it
/// is cut, so that a key across the cut is not left half shown (escapes take up to 12
/// bytes a character, hence the margin).
pub(crate) fn body_snippet(body: &str) -> String {
    let head: String = body.chars().take(SNIPPET_CHARS * 16).collect();
    snippet(&redacted(&head))
}

/// `(error.code or error.type, error.message)` from an OpenAI-style error body (or the
/// same keys at the top level), decoded
/// and redacted.
pub(crate) fn server_error(text: &str) -> (Option<String>, String) {
    let v: Option<Value> = serde_json::from_str(text).ok();
    // OpenAI, llama.cpp and Ollama nest it under "error"; vLLM (before 0.9) and others
    // answer {"object": "error", "message": ...} at the top level.
    let err = v.as_ref().and_then(|v| v.get("error").or(Some(v)));
    let field = |k: &str| {
        err.and_then(|e| e.get(k))
            .and_then(Value::as_str)
            .map(str::to_string)
    };
    let code = field("code")
        .or_else(|| field("type"))
        .map(|c| redacted(&c));
    match field("message").or_else(|| err.and_then(Value::as_str).map(str::to_string)) {
        Some(message) => (code, snippet(&redacted(&message))),
        None => (code, body_snippet(text.trim())),
    }
}

/// Whether an error body refuses the request's `response_format`: llama-cpp-python
/// answers a `json_schema` with HTTP 500 and pydantic's "Input should be 'text' or
/// 'json_object'" at `('body', 'response_format', 'type')`; llama.cpp forks with
/// "response_format type must be one of ..."; others with a 400 or 422 naming the field.
pub(crate) fn refuses_format(status: u16, text: &str) -> bool {
    let text = text.to_lowercase();
    matches!(status, 400 | 422 | 500)
        && (text.contains("response_format") || text.contains("json_schema"))
}

/// An error and every cause under it, each once: "error sending request: client error
/// (Connect): tcp connect error: Connection refused (os error 111)", where the error's
/// own text drops the cause.
pub(crate) fn with_causes(error: &dyn std::error::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut next: Option<&dyn std::error::Error> = Some(error);
    while let Some(e) = next {
        let text = e.to_string();
        if !parts.iter().any(|p| p.contains(&text)) {
            parts.push(text);
        }
        next = e.source();
    }
    redacted(&parts.join(": "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refused_response_format_is_told_from_other_errors() {
        // llama-cpp-python's body for a json_schema (errors.py wraps pydantic's).
        let body = r#"{"error": {"message": "[{'type': 'literal_error', 'loc': ('body', 'response_format', 'type'), 'msg': \"Input should be 'text' or 'json_object'\", 'input': 'json_schema'}]", "type": "internal_server_error", "param": null, "code": null}}"#;
        assert!(refuses_format(500, body));
        assert!(refuses_format(
            400,
            "response_format type must be one of \"text\""
        ));
        assert!(!refuses_format(
            500,
            r#"{"error": {"message": "CUDA out of memory"}}"#
        ));
        assert!(!refuses_format(503, body));
    }

    #[test]
    fn a_top_level_error_message_is_read() {
        let vllm = r#"{"object": "error", "message": "The model `x` does not exist.", "type": "NotFoundError", "code": 404}"#;
        assert_eq!(server_error(vllm).1, "The model `x` does not exist.");
    }
}
