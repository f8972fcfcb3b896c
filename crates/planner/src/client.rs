//! An OpenAI-compatible chat-completions client (OpenAI, vLLM, Ollama, llama.cpp).
//!
//! reqwest with rustls on tokio; connect and per-attempt timeouts; retries on 408, 429,
//! 5xx, timeouts and connection errors with exponential backoff and jitter that honour
//! `retry-after-ms` and `Retry-After`; no retry on `insufficient_quota`. The API key is
//! sent as a bearer token and never appears in `Debug` output, logs or errors: every key
//! is registered with [`deligrasp_core::secret`], and whatever the server sends is decoded
//! first, then redacted (an echo JSON-escaped as `\u0073k-...` is caught too).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use rand::Rng;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::llm_error::{body_snippet, redacted, refuses_format, server_error, with_causes};
use crate::sleep::{Sleeper, TokioSleeper};
use crate::LlmError;

/// An API key. Its `Debug` prints `ApiKey(<redacted>)`; it has no `Display`. Making one
/// registers it with [`deligrasp_core::secret::register`], so that everything the process
/// writes has it redacted.
///
/// ```
/// let key = deligrasp_planner::ApiKey::new("sk-secret");
/// assert_eq!(format!("{key:?}"), "ApiKey(<redacted>)");
/// ```
#[derive(Clone, PartialEq, Eq)]
pub struct ApiKey(String);

impl ApiKey {
    /// Wraps a key, and registers it as a secret.
    pub fn new(key: impl Into<String>) -> Self {
        let key = key.into();
        deligrasp_core::secret::register(&key);
        ApiKey(key)
    }

    /// Reads the key from the environment variable `var`; `None` when unset or empty.
    pub fn from_env(var: &str) -> Option<Self> {
        std::env::var(var)
            .ok()
            .map(|k| k.trim().to_string())
            .filter(|k| !k.is_empty())
            .map(ApiKey::new)
    }

    fn expose(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Debug for ApiKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ApiKey(<redacted>)")
    }
}

/// How an ensemble of `n` replies is requested.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SamplingMode {
    /// One request with `n` choices; if the server returns fewer, the rest as
    /// concurrent requests (and concurrent requests from then on).
    #[default]
    Auto,
    /// One request with `n` choices only.
    Choices,
    /// `n` concurrent requests of one choice each.
    Parallel,
}

/// Where and how to ask. Durations are wall-clock.
#[derive(Debug, Clone, PartialEq)]
pub struct ClientConfig {
    /// Base URL of the API, e.g. `https://api.openai.com/v1` or `http://127.0.0.1:8080/v1`;
    /// `/chat/completions` is appended unless already there.
    pub base_url: String,
    /// Model name sent in the request.
    pub model: String,
    /// Sampling temperature (0 to 2).
    pub temperature: f64,
    /// TCP/TLS connect timeout.
    pub connect_timeout: Duration,
    /// Timeout of one attempt, from sending to the whole body received.
    pub timeout: Duration,
    /// Retries after the first attempt (so at most `max_retries + 1` attempts).
    pub max_retries: u32,
    /// First backoff; doubled per retry, with jitter in [50 %, 100 %].
    pub backoff_initial: Duration,
    /// Largest backoff.
    pub backoff_max: Duration,
    /// A server asking to wait longer than this (`Retry-After`) ends the retries.
    pub max_retry_after: Duration,
    /// `max_tokens` sent with the request, when set.
    pub max_tokens: Option<u32>,
    /// How ensembles are requested.
    pub sampling: SamplingMode,
}

impl Default for ClientConfig {
    fn default() -> Self {
        ClientConfig {
            base_url: "https://api.openai.com/v1".to_string(),
            model: "gpt-4o".to_string(),
            temperature: 0.7,
            connect_timeout: Duration::from_secs(10),
            timeout: Duration::from_secs(60),
            max_retries: 3,
            backoff_initial: Duration::from_millis(500),
            backoff_max: Duration::from_secs(8),
            max_retry_after: Duration::from_secs(60),
            max_tokens: None,
            sampling: SamplingMode::Auto,
        }
    }
}

/// One chat message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChatMessage {
    /// `system`, `user` or `assistant`.
    pub role: String,
    /// The text.
    pub content: String,
}

impl ChatMessage {
    /// A `user` message.
    pub fn user(content: impl Into<String>) -> Self {
        ChatMessage {
            role: "user".to_string(),
            content: content.into(),
        }
    }

    /// An `assistant` message.
    pub fn assistant(content: impl Into<String>) -> Self {
        ChatMessage {
            role: "assistant".to_string(),
            content: content.into(),
        }
    }
}

/// The answer to one chat request.
#[derive(Debug, Clone, PartialEq)]
pub struct Completion {
    /// The text of each choice (empty when the server sent none).
    pub choices: Vec<String>,
    /// HTTP attempts made.
    pub attempts: u32,
    /// A choice stopped at `max_tokens` (`finish_reason: "length"`).
    pub cut_short: bool,
    /// What the retries did (a timed-out attempt abandoned, and the wait before the
    /// next), for the caller's warnings.
    pub notes: Vec<String>,
}

#[derive(Deserialize)]
struct WireResponse {
    choices: Vec<WireChoice>,
}

#[derive(Deserialize)]
struct WireChoice {
    message: WireMessage,
    /// `length` when generation stopped at `max_tokens`.
    #[serde(default)]
    finish_reason: Option<String>,
}

#[derive(Deserialize)]
struct WireMessage {
    content: Option<String>,
}

/// What one attempt produced.
pub(crate) enum Attempt {
    Done(Completion),
    Retry {
        reason: String,
        after: Option<Duration>,
        /// The attempt ran out of time (and its request was dropped).
        timed_out: bool,
    },
    Fail(LlmError),
}

/// Retries after a timed-out attempt. A single-slot server (llama.cpp, Ollama by default)
/// may still be generating the abandoned answer; each blind retry would queue behind it.
const TIMEOUT_RETRIES: u32 = 1;

/// The client. Cloning is cheap (the connection pool is shared).
///
/// ```no_run
/// # async fn f() -> Result<(), deligrasp_planner::LlmError> {
/// use deligrasp_planner::{ApiKey, ChatMessage, ClientConfig, LlmClient};
/// let config = ClientConfig { base_url: "http://127.0.0.1:8080/v1".into(), ..Default::default() };
/// let client = LlmClient::new(config, ApiKey::from_env("OPENAI_API_KEY"))?;
/// let reply = client.chat(&[ChatMessage::user("Hello")], 1, None).await?;
/// println!("{}", reply.choices[0]);
/// # Ok(()) }
/// ```
#[derive(Debug, Clone)]
pub struct LlmClient {
    http: reqwest::Client,
    config: Arc<ClientConfig>,
    url: Arc<String>,
    key: Option<ApiKey>,
    n_unsupported: Arc<AtomicBool>,
    sleeper: Arc<dyn Sleeper>,
}

/// Largest response body read, bytes (16 MiB: a chat completion is a few KiB; this
/// bounds memory against a server that never stops sending).
const MAX_BODY_BYTES: usize = 16 << 20;

/// Longest wait a server's retry header is read as, s (a day): anything longer is
/// already far past `max_retry_after`, and `Duration` cannot hold every `f64`.
const RETRY_AFTER_CAP_S: f64 = 86_400.0;

/// `retry-after-ms` (milliseconds) or `Retry-After` (seconds; an HTTP date is ignored),
/// capped at a day.
fn retry_after(headers: &reqwest::header::HeaderMap) -> Option<Duration> {
    let num = |name: &str| {
        headers
            .get(name)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.trim().parse::<f64>().ok())
            .filter(|v| v.is_finite() && *v >= 0.0)
    };
    let seconds = num("retry-after-ms")
        .map(|ms| ms / 1000.0)
        .or_else(|| num("retry-after"))?;
    Some(Duration::from_secs_f64(seconds.min(RETRY_AFTER_CAP_S)))
}

impl LlmClient {
    /// Builds a client; `key` is sent as `Authorization: Bearer ...` when given.
    ///
    /// # Errors
    /// [`LlmError::Setup`] when the base URL is not http(s) or the HTTP client fails.
    pub fn new(config: ClientConfig, key: Option<ApiKey>) -> Result<Self, LlmError> {
        let base = config.base_url.trim().trim_end_matches('/');
        if !(base.starts_with("http://") || base.starts_with("https://")) {
            return Err(LlmError::Setup(format!(
                "base URL {base:?} must start with http:// or https:// (e.g. http://127.0.0.1:8080/v1)"
            )));
        }
        let url = if base.ends_with("/chat/completions") {
            base.to_string()
        } else {
            format!("{base}/chat/completions")
        };
        let http = reqwest::Client::builder()
            .connect_timeout(config.connect_timeout)
            .timeout(config.timeout)
            .build()
            .map_err(|e| LlmError::Setup(e.to_string()))?;
        Ok(LlmClient {
            http,
            config: Arc::new(config),
            url: Arc::new(url),
            key,
            n_unsupported: Arc::new(AtomicBool::new(false)),
            sleeper: Arc::new(TokioSleeper),
        })
    }

    /// Waits between attempts with `sleeper` instead of tokio's timer (tests record the
    /// waits asked for).
    pub fn with_sleeper(mut self, sleeper: Arc<dyn Sleeper>) -> Self {
        self.sleeper = sleeper;
        self
    }

    /// The configuration.
    pub fn config(&self) -> &ClientConfig {
        &self.config
    }

    /// The chat-completions endpoint.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// The model listing: `{base_url}/models`.
    pub fn models_url(&self) -> String {
        let base = self
            .url
            .strip_suffix("/chat/completions")
            .unwrap_or(&self.url);
        format!("{base}/models")
    }

    /// The HTTP client (for the model listing).
    pub(crate) fn http(&self) -> &reqwest::Client {
        &self.http
    }

    fn backoff(&self, retry: u32) -> Duration {
        let base = self
            .config
            .backoff_initial
            .saturating_mul(2u32.saturating_pow(retry.min(20)))
            .min(self.config.backoff_max);
        base.mul_f64(rand::thread_rng().gen_range(0.5..=1.0))
    }

    /// The same client sending `max_tokens` with every request (the connection pool is
    /// shared).
    pub fn with_max_tokens(&self, max_tokens: u32) -> LlmClient {
        let mut limited = self.clone();
        limited.config = Arc::new(ClientConfig {
            max_tokens: Some(max_tokens),
            ..(*self.config).clone()
        });
        limited
    }

    /// One chat request with `n` choices (`n` is omitted when 1), and an optional
    /// `response_format` object, with retries.
    ///
    /// A timed-out attempt is dropped, which closes its connection (llama-server then
    /// stops generating; llama-cpp-python finishes the abandoned answer first, up to
    /// `max_tokens`). It is retried once at most, and only after waiting as long as the
    /// attempt took, so that the retry does not queue behind the abandoned answer on a
    /// single-slot server; [`Completion::notes`] (or the error) says so.
    ///
    /// # Errors
    /// [`LlmError`]: quota, a refused request or `response_format`, retries exhausted,
    /// or a body that is not a chat completion.
    pub async fn chat(
        &self,
        messages: &[ChatMessage],
        n: u32,
        response_format: Option<&Value>,
    ) -> Result<Completion, LlmError> {
        let body = self.request_body(messages, n, response_format);
        let start = Instant::now();
        let mut attempts = 0;
        let mut timeouts = 0;
        let mut notes = Vec::new();
        loop {
            attempts += 1;
            let (reason, after, timed_out) = match self.attempt(&body).await {
                Attempt::Done(mut c) => {
                    c.attempts = attempts;
                    c.notes = notes;
                    return Ok(c);
                }
                Attempt::Fail(e) => return Err(e),
                Attempt::Retry {
                    reason,
                    after,
                    timed_out,
                } => (reason, after, timed_out),
            };
            let gave_up = |last: String| LlmError::GaveUp {
                url: self.url.to_string(),
                attempts,
                elapsed_ms: start.elapsed().as_millis(),
                last,
            };
            if timed_out {
                timeouts += 1;
            }
            if timed_out && timeouts > TIMEOUT_RETRIES {
                return Err(gave_up(format!(
                    "{reason}; timed out {timeouts} times, so not retried again (the server \
                     may be too slow for the answer's max_tokens {}: raise <llm_timeout_s> \
                     or lower <max_tokens>)",
                    self.max_tokens_text()
                )));
            }
            if attempts > self.config.max_retries {
                return Err(gave_up(reason));
            }
            let wait = match after {
                Some(w) if w > self.config.max_retry_after => {
                    return Err(LlmError::RetryTooLate {
                        url: self.url.to_string(),
                        wait_ms: w.as_millis(),
                        limit_ms: self.config.max_retry_after.as_millis(),
                    })
                }
                Some(w) => w,
                // Give a single-slot server the time the abandoned request had.
                None if timed_out => self.backoff(attempts - 1).max(self.config.timeout),
                None => self.backoff(attempts - 1),
            };
            if timed_out {
                notes.push(format!(
                    "attempt {attempts} {reason}: its request was dropped (closing the \
                     connection) and retried after waiting {} ms, so as not to queue behind \
                     the abandoned answer on a single-slot server",
                    wait.as_millis()
                ));
            }
            self.sleeper.sleep(wait).await;
        }
    }

    /// `max_tokens` as sent, for messages.
    fn max_tokens_text(&self) -> String {
        self.config
            .max_tokens
            .map_or("(none sent)".to_string(), |t| t.to_string())
    }

    fn request_body(&self, messages: &[ChatMessage], n: u32, rf: Option<&Value>) -> Value {
        let mut body = serde_json::Map::new();
        body.insert("model".into(), self.config.model.clone().into());
        body.insert(
            "messages".into(),
            serde_json::to_value(messages).unwrap_or(Value::Null),
        );
        body.insert("temperature".into(), self.config.temperature.into());
        if n > 1 {
            body.insert("n".into(), n.into());
        }
        if let Some(rf) = rf {
            body.insert("response_format".into(), rf.clone());
        }
        if let Some(t) = self.config.max_tokens {
            body.insert("max_tokens".into(), t.into());
        }
        Value::Object(body)
    }

    /// Sends `request` (with the key, when there is one) and reads the whole body,
    /// at most [`MAX_BODY_BYTES`]: `(status, retry-after, body text)`.
    pub(crate) async fn exchange(
        &self,
        request: reqwest::RequestBuilder,
    ) -> Result<(u16, Option<Duration>, String), Attempt> {
        let request = match &self.key {
            Some(k) => request.bearer_auth(k.expose()),
            None => request,
        };
        let mut resp = request.send().await.map_err(|e| {
            let kind = if e.is_timeout() {
                "timed out"
            } else if e.is_connect() {
                "could not connect"
            } else {
                "request failed"
            };
            let timed_out = e.is_timeout();
            Attempt::Retry {
                // The causes: "connection refused", a DNS or TLS failure.
                reason: format!("{kind}: {}", with_causes(&e.without_url())),
                after: None,
                timed_out,
            }
        })?;
        let status = resp.status().as_u16();
        let after = retry_after(resp.headers());
        let mut body = Vec::new();
        loop {
            match resp.chunk().await {
                Ok(Some(chunk)) => {
                    if body.len() + chunk.len() > MAX_BODY_BYTES {
                        return Err(Attempt::Fail(LlmError::InvalidBody {
                            url: self.url.to_string(),
                            message: format!("the body is longer than {MAX_BODY_BYTES} bytes"),
                            snippet: body_snippet(&String::from_utf8_lossy(&body)),
                        }));
                    }
                    body.extend_from_slice(&chunk);
                }
                Ok(None) => break,
                Err(e) => {
                    let timed_out = e.is_timeout();
                    return Err(Attempt::Retry {
                        reason: format!(
                            "reading the body failed ({}): {}",
                            if timed_out { "timed out" } else { "error" },
                            with_causes(&e.without_url())
                        ),
                        after: None,
                        timed_out,
                    });
                }
            }
        }
        // Decoded first, then redacted (by the callers): the raw body may hold the key
        // escaped.
        Ok((status, after, String::from_utf8_lossy(&body).into_owned()))
    }

    async fn attempt(&self, body: &Value) -> Attempt {
        let request = self.http.post(self.url.as_str()).json(body);
        let (status, after, text) = match self.exchange(request).await {
            Ok(answer) => answer,
            Err(attempt) => return attempt,
        };
        if status == 200 {
            return self.completion(&text);
        }
        let (code, message) = server_error(&text);
        if code.as_deref() == Some("insufficient_quota") {
            return Attempt::Fail(LlmError::InsufficientQuota {
                url: self.url.to_string(),
                message,
            });
        }
        if let Some(form) = body
            .get("response_format")
            .and_then(|rf| rf.get("type"))
            .and_then(Value::as_str)
            .filter(|_| refuses_format(status, &text))
        {
            // Not transient: the same form would be refused again.
            return Attempt::Fail(LlmError::FormatRefused {
                url: self.url.to_string(),
                status,
                form: form.to_string(),
                message,
            });
        }
        if status == 408 || status == 429 || (500..600).contains(&status) {
            return Attempt::Retry {
                reason: format!("HTTP {status}: {message}"),
                after,
                timed_out: false,
            };
        }
        let hint = match status {
            401 | 403 => " (check the API key in the environment variable named by <api_key_env> (planner.api_key_env in the config), default OPENAI_API_KEY)",
            404 => " (check <llm_base_url>, e.g. http://127.0.0.1:8080/v1, and <model>)",
            _ => "",
        };
        Attempt::Fail(LlmError::Rejected {
            url: self.url.to_string(),
            status,
            message,
            hint,
        })
    }

    /// A 200 body read as a chat completion.
    fn completion(&self, text: &str) -> Attempt {
        match serde_json::from_str::<WireResponse>(text) {
            Ok(w) => Attempt::Done(Completion {
                cut_short: w
                    .choices
                    .iter()
                    .any(|c| c.finish_reason.as_deref() == Some("length")),
                choices: w
                    .choices
                    .into_iter()
                    .map(|c| redacted(&c.message.content.unwrap_or_default()))
                    .collect(),
                attempts: 0,
                notes: Vec::new(),
            }),
            Err(e) => Attempt::Fail(LlmError::InvalidBody {
                url: self.url.to_string(),
                message: redacted(&e.to_string()),
                snippet: body_snippet(text),
            }),
        }
    }

    /// `n` replies to the same messages, each a text or the error that replaced it,
    /// requested as [`ClientConfig::sampling`] says. The requests run concurrently.
    pub async fn sample(
        &self,
        messages: &[ChatMessage],
        n: u32,
        response_format: Option<&Value>,
    ) -> Samples {
        let n = n.max(1);
        let use_choices = n > 1
            && match self.config.sampling {
                SamplingMode::Choices => true,
                SamplingMode::Parallel => false,
                SamplingMode::Auto => !self.n_unsupported.load(Ordering::Relaxed),
            };
        let mut out = Samples::default();
        if use_choices || n == 1 {
            match self.chat(messages, n, response_format).await {
                Ok(c) => out.add(c, n as usize),
                Err(e) => {
                    out.replies.push(Err(e));
                    return out;
                }
            }
            if out.replies.len() >= n as usize || self.config.sampling == SamplingMode::Choices {
                return out;
            }
            self.n_unsupported.store(true, Ordering::Relaxed);
        }
        let missing = n as usize - out.replies.len().min(n as usize);
        let mut set = tokio::task::JoinSet::new();
        for _ in 0..missing {
            let client = self.clone();
            let messages = messages.to_vec();
            let rf = response_format.cloned();
            set.spawn(async move { client.chat(&messages, 1, rf.as_ref()).await });
        }
        while let Some(joined) = set.join_next().await {
            match joined {
                Ok(Ok(c)) => out.add(c, 1),
                Ok(Err(e)) => out.replies.push(Err(e)),
                Err(e) => out
                    .replies
                    .push(Err(LlmError::Setup(format!("task failed: {e}")))),
            }
        }
        out
    }
}

/// The replies [`LlmClient::sample`] got, and what happened on the way.
#[derive(Debug, Default)]
pub struct Samples {
    /// Each reply's text, or the error that replaced it.
    pub replies: Vec<Result<String, LlmError>>,
    /// A reply stopped at `max_tokens`.
    pub cut_short: bool,
    /// The retries' notes ([`Completion::notes`]).
    pub notes: Vec<String>,
}

impl Samples {
    /// Takes up to `n` choices of `c`.
    fn add(&mut self, c: Completion, n: usize) {
        self.cut_short |= c.cut_short;
        self.notes.extend(c.notes);
        self.replies.extend(c.choices.into_iter().take(n).map(Ok));
    }
}
