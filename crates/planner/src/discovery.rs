//! What a server is and takes, asked once (`GET {base_url}/models`) and remembered in the
//! cache directory per base URL and model, so a second run asks nothing.
//!
//! The listing tells the model names the server has (a model it does not list is
//! refused: llama-cpp-python and llama-server would answer with whatever model is
//! loaded) and, in `owned_by`, which server it is:
//! - `"me"`: llama-cpp-python (`llama_cpp/server/app.py`, `get_models`), which takes
//!   only `json_object` with a schema;
//! - `"llamacpp"`: llama.cpp's `llama-server` (`tools/server/server-context.cpp`);
//! - `"vllm"`: vLLM (`ModelCard.owned_by` in `vllm/entrypoints/openai/protocol.py`);
//! - the model's namespace for Ollama, `"library"` for its own models
//!   (`openai/openai.go`, `ToListCompletion`; docs/api/openai-compatibility.mdx);
//! - `"openai"`, `"system"` and the like for OpenAI.
//!
//! All but llama-cpp-python take `json_schema`, so it is tried first there and a server
//! that still refuses it falls back (see [`JsonMode::fallback`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::client::Attempt;
use crate::llm_error::{redacted, server_error};
use crate::{JsonMode, LlmClient};

/// One model a server lists.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
pub struct ModelCard {
    /// The name requests use.
    pub id: String,
    /// Who owns it: which server this is (see the module's documentation).
    #[serde(default)]
    pub owned_by: Option<String>,
    /// Other names it answers to (llama-server's `--alias`).
    #[serde(default)]
    pub aliases: Vec<String>,
}

impl ModelCard {
    /// Whether a request for `model` reaches this model: its id or an alias, or (Ollama)
    /// the id without its `:latest` tag.
    pub fn answers_to(&self, model: &str) -> bool {
        let model = model.trim();
        self.id == model
            || self.aliases.iter().any(|a| a == model)
            || self.id.strip_suffix(":latest") == Some(model)
    }

    /// The server it was listed by, in words, for messages.
    pub fn server(&self) -> &'static str {
        match self.owned_by.as_deref() {
            Some("me") => "llama-cpp-python",
            Some("llamacpp") => "llama.cpp's llama-server",
            Some("vllm") => "vLLM",
            Some("library") => "Ollama",
            Some("openai" | "system" | "openai-internal") => "OpenAI",
            _ => "an OpenAI-compatible server",
        }
    }

    /// The first structured-output form to try with this server.
    pub fn first_json_mode(&self) -> JsonMode {
        match self.owned_by.as_deref() {
            // `Literal["text", "json_object"]`: a json_schema is an HTTP 500.
            Some("me") => JsonMode::JsonObject,
            _ => JsonMode::JsonSchema,
        }
    }
}

#[derive(Deserialize)]
struct ModelList {
    data: Vec<ModelCard>,
}

/// How long the listing may take: it is one small document (and llama-cpp-python
/// answers it only between generations).
const LISTING_TIMEOUT: Duration = Duration::from_secs(10);

/// Why a listing could not be had.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct NoListing {
    /// What went wrong.
    pub reason: String,
    /// It may work next time (a timeout: llama-cpp-python answers the listing only
    /// between generations; a refused connection): nothing is remembered of it.
    pub transient: bool,
}

/// The models the server at `client`'s base URL lists, or why they could not be had.
pub(crate) async fn list_models(client: &LlmClient) -> Result<Vec<ModelCard>, NoListing> {
    let url = client.models_url();
    let request = client.http().get(url).timeout(LISTING_TIMEOUT);
    let no = |reason: String, transient: bool| NoListing { reason, transient };
    let (status, _, text) = match client.exchange(request).await {
        Ok(answer) => answer,
        Err(Attempt::Retry { reason, .. }) => return Err(no(reason, true)),
        Err(Attempt::Fail(e)) => return Err(no(e.to_string(), false)),
        Err(Attempt::Done(_)) => return Err(no("no listing".to_string(), false)),
    };
    if status != 200 {
        let transient = status == 408 || status == 429 || status >= 500;
        let reason = format!("HTTP {status}: {}", server_error(&text).1);
        return Err(no(reason, transient));
    }
    serde_json::from_str::<ModelList>(&text)
        .map(|l| l.data)
        .map_err(|e| {
            no(
                format!("not a model list: {}", redacted(&e.to_string())),
                false,
            )
        })
}

/// What is remembered about one server and model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ServerRecord {
    /// The structured-output form the server took (never `auto`).
    pub json_mode: JsonMode,
    /// The listing's `owned_by`, when there was a listing.
    pub owned_by: Option<String>,
    /// Whether the listing named the model (`false`: there was no listing).
    pub model_listed: bool,
    /// When it was stored, seconds since the Unix epoch.
    pub stored_unix_s: u64,
}

/// Version of the server file's format.
const SERVERS_VERSION: u32 = 1;

#[derive(Debug, Default, Serialize, Deserialize)]
struct ServersFile {
    version: u32,
    servers: BTreeMap<String, ServerRecord>,
}

/// The remembered servers: one JSON file (`llm_servers.json` beside the property cache).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServerStore {
    path: PathBuf,
}

/// The key of a server and model: the base URL without a trailing `/` or
/// `/chat/completions`, and the model name.
fn key(base_url: &str, model: &str) -> String {
    let base = base_url.trim().trim_end_matches('/');
    let base = base.strip_suffix("/chat/completions").unwrap_or(base);
    format!("{base}|{}", model.trim())
}

impl ServerStore {
    /// The store in `path` (read when asked; a missing or unreadable file is empty).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        ServerStore { path: path.into() }
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn read(&self) -> ServersFile {
        std::fs::read_to_string(&self.path)
            .ok()
            .and_then(|t| serde_json::from_str::<ServersFile>(&t).ok())
            .filter(|f| f.version == SERVERS_VERSION)
            .unwrap_or_default()
    }

    /// What is remembered about `model` at `base_url`.
    pub fn get(&self, base_url: &str, model: &str) -> Option<ServerRecord> {
        self.read().servers.remove(&key(base_url, model))
    }

    /// Remembers `record` for `model` at `base_url`, writing the file atomically.
    ///
    /// # Errors
    /// [`crate::CacheError::Io`] naming the file.
    pub fn put(
        &self,
        base_url: &str,
        model: &str,
        record: ServerRecord,
    ) -> Result<(), crate::CacheError> {
        let mut file = self.read();
        file.version = SERVERS_VERSION;
        file.servers.insert(key(base_url, model), record);
        let text = serde_json::to_string_pretty(&file).map_err(|e| crate::CacheError::Io {
            path: self.path.clone(),
            message: format!("cannot serialise: {e}"),
        })?;
        crate::cache::write_atomically(&self.path, &text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_key_ignores_how_the_base_url_is_spelled() {
        assert_eq!(
            key("http://127.0.0.1:8080/v1/", "m"),
            key("http://127.0.0.1:8080/v1/chat/completions", " m ")
        );
    }

    #[test]
    fn a_model_answers_to_its_id_alias_or_untagged_name() {
        let card = |id: &str, aliases: &[&str]| ModelCard {
            id: id.to_string(),
            owned_by: None,
            aliases: aliases.iter().map(|a| a.to_string()).collect(),
        };
        assert!(card("llama3.2:latest", &[]).answers_to("llama3.2"));
        assert!(card("/models/smollm2.gguf", &["smollm2"]).answers_to("smollm2"));
        assert!(!card("llama3.2:1b", &[]).answers_to("llama3.2"));
    }

    #[test]
    fn the_store_remembers_per_server_and_model() {
        let dir = tempfile::tempdir().unwrap();
        let store = ServerStore::new(dir.path().join("sub").join("llm_servers.json"));
        assert_eq!(store.get("http://a/v1", "m"), None);
        let record = ServerRecord {
            json_mode: JsonMode::JsonObject,
            owned_by: Some("me".into()),
            model_listed: true,
            stored_unix_s: 1,
        };
        store.put("http://a/v1", "m", record.clone()).unwrap();
        assert_eq!(store.get("http://a/v1/", "m"), Some(record));
        assert_eq!(store.get("http://a/v1", "other"), None);
    }
}
