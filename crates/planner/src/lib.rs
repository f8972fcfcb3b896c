//! Prompts for, and parsers of, the LLM side of DeliGrasp.
//!
//! An LLM is asked (see [`render`]) to describe a grasp: the object's mass,
//! friction coefficient and spring constant, the goal aperture and the slip
//! response. Its answer is parsed into a typed, range-checked [`ParsedPlan`]
//! (or a [`DirectPlan`] for the DG-D ablation). Nothing the LLM writes is
//! ever executed: text becomes numbers, and numbers outside physical or
//! gripper limits are errors that name the field and quote the line.
//!
//! ```
//! use deligrasp_planner::{parse_descriptor, render, ApertureRange, PromptInputs, PromptVariant};
//! let prompt = render(PromptVariant::Descriptor, &PromptInputs::grasp("pick", "mandarin", 50.0))?;
//! assert!(prompt.contains("mandarin"));
//! // ... send `prompt` to a model; a reply with a negative mass is refused:
//! let reply = "[start of description]\n* The object has an approximate mass of \u{2212}5 grams\n[end of description]";
//! let err = parse_descriptor(reply, &ApertureRange::default()).unwrap_err();
//! assert!(err.to_string().contains("mass_g"));
//! # Ok::<(), deligrasp_planner::RenderError>(())
//! ```
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing,
        clippy::todo
    )
)]

mod ask;
mod budget;
mod cache;
mod client;
mod derive;
mod discovery;
mod ensemble;
mod error;
mod json;
mod llm_error;
mod number;
mod plan;
mod planner;
mod prompts;
mod re;
mod sleep;
mod structured;
mod template;
mod text;
mod validate;

pub use budget::{
    default_max_tokens, ripeness_max_tokens, tokens_at_most, CHARS_PER_TOKEN_BOUND, MARGIN,
};
pub use cache::{
    default_cache_path, normalize_description, CacheEntry, CacheError, CacheHit, CacheKey,
    PropertyCache, Seed, CACHE_VERSION,
};
pub use client::{ApiKey, ChatMessage, ClientConfig, Completion, LlmClient, Samples, SamplingMode};
pub use derive::{derive, derive_as, derive_direct, derive_llm_plan, GraspPlan, LlmPlan, Variant};
pub use discovery::{ModelCard, ServerRecord, ServerStore};
pub use ensemble::{combine, mode, quorum, EnsembleError, FieldAgreement};
pub use error::{Field, ParseError};
pub use json::{
    parse_json_response, plan_json_schema, response_format_json_schema, JsonPlan, JSON_KEYS,
};
pub use llm_error::LlmError;
pub use plan::{
    ApertureRange, DeviationDirection, DirectPlan, ExampleMass, ForceDeviation, Level,
    MassComparisons, MassRelation, ParsedPlan, RipenessItem, RipenessRanking,
};
pub use planner::{
    apertures, block_on, block_on_until, build_prompt, parse_reply, Answer, CachePolicy, PlanError,
    PlanQuery, PlanSource, Planner, ResponseFormat, RipenessAnswer, StructuredOutput,
    JSON_FORMAT_PROMPT, REPAIR_PROMPT,
};
pub use prompts::{
    render, render_str, PromptInputs, PromptVariant, RenderError, StiffnessMeasurement,
};
pub use sleep::{SleepFuture, Sleeper, TokioSleeper};
pub use structured::JsonMode;
pub use template::{parse_descriptor, parse_direct, parse_ripeness};

/// `true` for verbs that ask to feel the object rather than pick it up (an incomplete
/// grasp: close to the force, then open again).
///
/// ```
/// assert!(deligrasp_planner::is_check_verb("check ripeness"));
/// assert!(!deligrasp_planner::is_check_verb("pick"));
/// ```
pub fn is_check_verb(verb: &str) -> bool {
    let verb = verb.to_lowercase();
    ["check", "inspect", "feel", "squeeze test", "measure"]
        .iter()
        .any(|v| verb.contains(v))
}
