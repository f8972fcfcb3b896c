//! The planning path: property cache, then the LLM (prompt, sample, parse, one repair
//! re-ask, ensemble). Nothing the model writes is executed: replies become numbers.

use std::sync::Arc;

use deligrasp_core::GripperLimits;
use serde::{Deserialize, Serialize};

use crate::ask::Profile;
use crate::{
    parse_descriptor, parse_direct, parse_json_response, render, ApertureRange, CacheHit, CacheKey,
    EnsembleError, FieldAgreement, JsonMode, LlmClient, LlmError, LlmPlan, ParseError,
    PromptInputs, PropertyCache, RenderError, ServerStore, Variant,
};

/// The instructions appended to a descriptor prompt for the JSON answer format.
pub const JSON_FORMAT_PROMPT: &str = include_str!("../../../prompts/json_format.txt");
/// The repair re-ask; `{{error}}` is replaced by the parse error.
pub const REPAIR_PROMPT: &str = include_str!("../../../prompts/repair.txt");

/// The answer format asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ResponseFormat {
    /// The bracketed description template (any model).
    #[default]
    Text,
    /// One JSON object with a schema sent as `response_format`.
    Json,
}

impl std::str::FromStr for ResponseFormat {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim().to_lowercase().as_str() {
            "text" | "template" => Ok(ResponseFormat::Text),
            "json" => Ok(ResponseFormat::Json),
            other => Err(format!("unknown format {other:?}: expected text or json")),
        }
    }
}

/// What to plan.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanQuery {
    /// The object, in words.
    pub description: String,
    /// The grasp verb, e.g. `pick`, `check ripeness`.
    pub verb: String,
    /// The object's width across the fingers, mm (needed for a prompt).
    pub width_mm: Option<f64>,
    /// Which prompt.
    pub variant: Variant,
    /// Which answer format.
    pub format: ResponseFormat,
    /// Answers to combine (the paper: 10, at least 5 valid).
    pub samples: u32,
}

impl PlanQuery {
    /// A single-sample DG `pick` query in the text format.
    pub fn new(description: &str) -> Self {
        PlanQuery {
            description: description.to_string(),
            verb: "pick".to_string(),
            width_mm: None,
            variant: Variant::Dg,
            format: ResponseFormat::Text,
            samples: 1,
        }
    }
}

/// Where a plan's estimates came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanSource {
    /// The property cache file.
    Cache,
    /// The built-in seed (the paper's estimates).
    Seed,
    /// The LLM, just now.
    Llm,
    /// A saved response.
    ResponseFile,
}

impl PlanSource {
    /// The name used in output.
    pub fn name(self) -> &'static str {
        match self {
            PlanSource::Cache => "cache",
            PlanSource::Seed => "seed",
            PlanSource::Llm => "llm",
            PlanSource::ResponseFile => "response_file",
        }
    }
}

/// An answer with everything known about how it was obtained.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Answer {
    /// The (combined) answer.
    pub plan: LlmPlan,
    /// Where it came from.
    pub source: PlanSource,
    /// The model (empty when not asked).
    pub model: String,
    /// Answers requested.
    pub samples_requested: u32,
    /// Valid answers.
    pub samples_valid: u32,
    /// Repair re-asks made.
    pub repairs: u32,
    /// Agreement per field (empty for a single answer or the cache).
    pub agreement: Vec<FieldAgreement>,
    /// Time spent asking the LLM, ms (0 for the cache).
    pub llm_ms: f64,
    /// The prompt sent (empty for the cache).
    pub prompt: String,
    /// The raw replies.
    pub replies: Vec<String>,
    /// Cache and planning notes.
    pub warnings: Vec<String>,
    /// How a JSON answer was asked for (`None`: a text answer, or none asked).
    pub structured_output: Option<StructuredOutput>,
}

/// The structured-output form a JSON answer was asked in, and why that one.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct StructuredOutput {
    /// The form (never [`JsonMode::Auto`]).
    pub json_mode: JsonMode,
    /// Why: configured, what the server's listing said, remembered, or a fallback.
    pub why: String,
}

impl Answer {
    /// An answer parsed from a saved reply (a response file, or text handed in from
    /// Python): nothing was asked, the reply is kept as the only one.
    pub fn from_saved_reply(plan: LlmPlan, reply: String) -> Self {
        Self {
            plan,
            source: PlanSource::ResponseFile,
            model: String::new(),
            samples_requested: 1,
            samples_valid: 1,
            repairs: 0,
            agreement: Vec::new(),
            llm_ms: 0.0,
            prompt: String::new(),
            replies: vec![reply],
            warnings: Vec::new(),
            structured_output: None,
        }
    }
}

/// Why no plan was made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// No LLM is configured and the cache has no answer.
    #[error(
        "no estimates for {description:?}: it is not in the property cache and no LLM is configured.\n  \
         Configure one: [planner] base_url = \"http://127.0.0.1:8080/v1\" and model = \"...\" in \
         deligrasp.toml, or <llm_base_url>=URL <model>=M (the API key, if the server needs one, \
         goes in the environment variable OPENAI_API_KEY or the one named by planner.api_key_env)"
    )]
    NotConfigured {
        /// The description.
        description: String,
    },
    /// A prompt needs the object's width.
    #[error("missing width_mm: the prompt needs the object's width across the fingers; give <width_mm>=W (mm)")]
    MissingWidth,
    /// The combination asked for is not supported.
    #[error("{0}")]
    Unsupported(String),
    /// A value of the query is out of range (checked before any prompt is built).
    #[error("{0}")]
    Input(#[from] deligrasp_core::InputError),
    /// The prompt could not be rendered.
    #[error("prompt: {0}")]
    Render(#[from] RenderError),
    /// The LLM request failed.
    #[error("{0}")]
    Llm(#[from] LlmError),
    /// The reply did not parse (after the repair re-ask).
    #[error("the LLM's answer could not be used: {0}")]
    Parse(#[from] ParseError),
    /// Too few valid answers in an ensemble.
    #[error("ensemble: {0}")]
    Ensemble(#[from] EnsembleError),
    /// Asked to stop while waiting for the LLM (the request was dropped, closing its
    /// connection).
    #[error("stopped while waiting for the LLM")]
    Cancelled,
    /// The server does not list the model asked for (llama.cpp servers would answer with
    /// whatever model they have loaded, and the answer be cached under the wrong name).
    #[error(
        "the LLM server at {url} has no model {model:?}; it lists {}: pass one as <model> \
         (or [planner] model)",
        list_names(.available)
    )]
    UnknownModel {
        /// The listing asked.
        url: String,
        /// The model asked for.
        model: String,
        /// The models the server lists.
        available: Vec<String>,
    },
    /// The server refused the structured-output form asked for, and no other was tried.
    #[error("{error}{}", match .next {
        Some(next) => format!("; <json_mode>={} (or auto, which falls back by itself) may work", next.name()),
        None => "; it refuses every form: use <format>=text".to_string(),
    })]
    FormRefused {
        /// The refusal.
        error: LlmError,
        /// The form to try next, if any.
        next: Option<JsonMode>,
    },
    /// The answer stopped at `max_tokens` before it was complete.
    #[error(
        "the LLM's answer stopped at max_tokens = {max_tokens} before it was complete ({error}); \
         raise <max_tokens>"
    )]
    Truncated {
        /// The limit sent.
        max_tokens: u32,
        /// Why what came could not be used.
        error: ParseError,
    },
}

/// Most model names an error lists.
const LISTED_NAMES: usize = 20;

/// `"a", "b" and 3 more`.
fn list_names(names: &[String]) -> String {
    if names.is_empty() {
        return "no models".to_string();
    }
    let shown: Vec<String> = names
        .iter()
        .take(LISTED_NAMES)
        .map(|n| format!("{n:?}"))
        .collect();
    match names.len().saturating_sub(LISTED_NAMES) {
        0 => shown.join(", "),
        more => format!("{} and {more} more", shown.join(", ")),
    }
}

/// Parses one reply to `variant` in `format`.
///
/// # Errors
/// [`ParseError`] naming the field, or [`ParseError::NoDescriptionBlock`] etc.
///
/// ```
/// use deligrasp_planner::{parse_reply, ApertureRange, ResponseFormat, Variant};
/// let json = r#"{"grasp_description": "pick", "complete_grasp": true, "weight": null, "mass_g": 5,
///   "compliance": null, "k_n_per_m": 50, "friction_coefficient": 0.8,
///   "goal_aperture_mm": 18, "dx_mm": 1, "df_n": 0.01, "force_deviation": null}"#;
/// let plan = parse_reply(json, Variant::Dg, ResponseFormat::Json, &ApertureRange::default())?;
/// # Ok::<(), deligrasp_planner::ParseError>(())
/// ```
pub fn parse_reply(
    text: &str,
    variant: Variant,
    format: ResponseFormat,
    apertures: &ApertureRange,
) -> Result<LlmPlan, ParseError> {
    match (variant, format) {
        (Variant::Direct, _) => parse_direct(text, apertures).map(LlmPlan::Direct),
        (_, ResponseFormat::Json) => parse_json_response(text, apertures).map(LlmPlan::Descriptor),
        (_, ResponseFormat::Text) => parse_descriptor(text, apertures).map(LlmPlan::Descriptor),
    }
}

/// The gripper's aperture range and finest step for the parsers.
pub fn apertures(limits: &GripperLimits) -> ApertureRange {
    ApertureRange {
        min_mm: limits.min_aperture_mm,
        max_mm: limits.max_aperture_mm,
        min_dx_mm: limits.min_dx_mm,
    }
}

/// Renders the prompt for `query` with the gripper's limits.
///
/// # Errors
/// [`PlanError::MissingWidth`], [`PlanError::Input`] for a width the gripper cannot
/// open to ([`deligrasp_core::bounds::width_mm`]), [`PlanError::Unsupported`] (JSON with
/// `direct`), or a render error.
pub fn build_prompt(query: &PlanQuery, limits: &GripperLimits) -> Result<String, PlanError> {
    let width_mm = query.width_mm.ok_or(PlanError::MissingWidth)?;
    deligrasp_core::bounds::width_mm(limits.min_aperture_mm, limits.max_aperture_mm)
        .check("width_mm", width_mm)?;
    if query.variant == Variant::Direct && query.format == ResponseFormat::Json {
        return Err(PlanError::Unsupported(
            "the JSON format covers the dg and cot variants; use <format>=text with <variant>=direct"
                .to_string(),
        ));
    }
    let inputs = PromptInputs {
        min_force_n: limits.min_force_n,
        max_force_n: limits.max_force_n,
        min_aperture_mm: limits.min_aperture_mm,
        max_aperture_mm: limits.max_aperture_mm,
        ..PromptInputs::grasp(&query.verb, &query.description, width_mm)
    };
    let mut prompt = render(query.variant.prompt(), &inputs)?;
    if query.format == ResponseFormat::Json {
        prompt.push_str(JSON_FORMAT_PROMPT);
    }
    Ok(prompt)
}

/// Plans through the cache and, when configured, the LLM.
///
/// ```no_run
/// # async fn f() -> Result<(), deligrasp_planner::PlanError> {
/// use deligrasp_planner::{ClientConfig, LlmClient, PlanQuery, Planner};
/// let client = LlmClient::new(ClientConfig { base_url: "http://127.0.0.1:8080/v1".into(),
///     ..Default::default() }, None)?;
/// let planner = Planner::new(Some(client), Default::default(), Default::default());
/// let mut query = PlanQuery::new("paper cup filled with water");
/// query.width_mm = Some(75.0);
/// query.samples = 10;
/// let answer = planner.ask(&query).await?;
/// println!("{} of {} valid", answer.samples_valid, answer.samples_requested);
/// # Ok(()) }
/// ```
#[derive(Debug, Clone)]
pub struct Planner {
    pub(crate) client: Option<LlmClient>,
    pub(crate) limits: GripperLimits,
    /// The configured form; [`JsonMode::Auto`]: discovered.
    pub(crate) json_mode: JsonMode,
    /// Where what each server takes is remembered (`None`: asked every run).
    pub(crate) servers: Option<ServerStore>,
    /// What this planner learnt of its server (asked once).
    pub(crate) profile: Arc<tokio::sync::Mutex<Option<Profile>>>,
}

/// Whether to read and write the cache.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CachePolicy {
    /// Skip the cache entirely (`--no-cache`).
    pub no_cache: bool,
    /// Ask the LLM even on a hit, and store the new answer (`--refresh`).
    pub refresh: bool,
    /// Never ask the LLM, even one configured: a miss is [`PlanError::NotConfigured`].
    /// The cache is still keyed by the configured model (`replay --verify`).
    pub offline: bool,
}

impl Planner {
    /// A planner; `client` is `None` when no LLM is configured (cache only).
    pub fn new(client: Option<LlmClient>, limits: GripperLimits, json_mode: JsonMode) -> Self {
        Planner {
            client,
            limits,
            json_mode,
            servers: None,
            profile: Arc::default(),
        }
    }

    /// Remembers what each server takes (its structured-output form, whether it lists the
    /// model) in `store`, so that a later run asks it nothing but the question.
    pub fn with_server_store(mut self, store: ServerStore) -> Self {
        self.servers = Some(store);
        self
    }

    /// The client, when an LLM is configured.
    pub fn client(&self) -> Option<&LlmClient> {
        self.client.as_ref()
    }

    /// The model name used in cache keys (the configured one, else `""`).
    pub fn model(&self) -> &str {
        self.client
            .as_ref()
            .map_or("", |c| c.config().model.as_str())
    }

    /// Cache first (unless `policy` says otherwise), then the LLM; a fresh LLM answer is
    /// stored in the cache (the file is written by [`PropertyCache::save`], here).
    ///
    /// # Errors
    /// [`PlanError::NotConfigured`] on a miss with no LLM; otherwise as [`Planner::ask`].
    /// A cache write failure becomes a warning.
    pub async fn plan(
        &self,
        query: &PlanQuery,
        cache: Option<&mut PropertyCache>,
        policy: CachePolicy,
    ) -> Result<Answer, PlanError> {
        let key = CacheKey::new(&query.description, &query.verb, query.variant, self.model());
        let cache = if policy.no_cache { None } else { cache };
        let may_ask = self.client.is_some() && !policy.offline;
        let mut cache_warnings = cache
            .as_ref()
            .map(|c| c.warnings.clone())
            .unwrap_or_default();
        if let Some(c) = cache.as_deref() {
            let hit = if policy.refresh && may_ask {
                None
            } else {
                c.get(&key)
            };
            if let Some((plan, hit)) = hit {
                return Ok(Answer {
                    plan,
                    source: match hit {
                        CacheHit::File => PlanSource::Cache,
                        CacheHit::Seed => PlanSource::Seed,
                    },
                    model: String::new(),
                    samples_requested: 0,
                    samples_valid: 0,
                    repairs: 0,
                    agreement: Vec::new(),
                    llm_ms: 0.0,
                    prompt: String::new(),
                    replies: Vec::new(),
                    warnings: cache_warnings,
                    structured_output: None,
                });
            }
        }
        if !may_ask {
            return Err(PlanError::NotConfigured {
                description: query.description.clone(),
            });
        }
        let mut answer = self.ask(query).await?;
        if let Some(c) = cache {
            c.insert(key, answer.plan.clone());
            if let Err(e) = c.save() {
                cache_warnings.push(format!("{e}; the answer was not cached"));
            }
        }
        answer.warnings.extend(cache_warnings);
        Ok(answer)
    }
}

/// Runs a future to completion on a single-threaded tokio runtime (for synchronous
/// callers such as the CLI).
///
/// # Errors
/// [`PlanError::Unsupported`] if the runtime cannot start.
pub fn block_on<F: std::future::Future>(future: F) -> Result<F::Output, PlanError> {
    block_on_until(future, || false)
}

/// How often [`block_on_until`] asks whether to stop.
const STOP_POLL: std::time::Duration = std::time::Duration::from_millis(20);

/// [`block_on`] that gives up with [`PlanError::Cancelled`] as soon as `stopped` says so
/// (asked every 20 ms): the future is dropped, which closes its connections, so a
/// server generating for nobody is told at once.
///
/// ```
/// let answer = deligrasp_planner::block_on_until(std::future::pending::<()>(), || true);
/// assert!(matches!(answer, Err(deligrasp_planner::PlanError::Cancelled)));
/// ```
pub fn block_on_until<F: std::future::Future>(
    future: F,
    stopped: impl Fn() -> bool,
) -> Result<F::Output, PlanError> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| PlanError::Unsupported(format!("cannot start the async runtime: {e}")))?;
    rt.block_on(async {
        let watch = async {
            let mut every = tokio::time::interval(STOP_POLL);
            while !stopped() {
                every.tick().await;
            }
        };
        tokio::select! {
            out = future => Ok(out),
            () = watch => Err(PlanError::Cancelled),
        }
    })
}

/// A ripeness answer with its prompt and raw reply.
#[derive(Debug, Clone, PartialEq)]
pub struct RipenessAnswer {
    /// Items ripest first, with days until best to eat.
    pub ranking: crate::RipenessRanking,
    /// The prompt sent.
    pub prompt: String,
    /// The raw reply used.
    pub reply: String,
    /// Time spent asking, ms.
    pub llm_ms: f64,
    /// What finding out about the server and the retries did.
    pub warnings: Vec<String>,
}
