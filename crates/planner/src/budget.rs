//! How many tokens an answer may take (`max_tokens`), per prompt: without a limit a
//! llama.cpp server generates until its context is full (3,141 tokens in 312 s in one
//! run), and a single-slot server stays busy with an abandoned answer.
//!
//! Measured on the corpus (`tests/fixtures`), the longest valid answer of each kind:
//! DG text 1,247 characters (`think_block.txt`, with its think block), CoT 1,117
//! (`cot_markdown.txt`), DG-D 519 (`direct_fenced.txt`), JSON 581 (`json_prose.json`),
//! ripeness 257 for three items (`ripeness.txt`). Tokens are bounded as characters / 2
//! (no offline tokenizer here: BPE tokenizers average 3-4 characters a token on English,
//! and even digit-by-digit ones stay above 2 on these answers), and each default leaves
//! at least half as much again (`tests/prompts.rs` holds every fixture to that).

use crate::{ResponseFormat, Variant};

/// Characters per token assumed when sizing a limit: fewer than any tokenizer uses.
pub const CHARS_PER_TOKEN_BOUND: usize = 2;

/// How much longer than the longest answer measured a limit is, at least.
pub const MARGIN: f64 = 1.5;

/// Default `max_tokens` of a DG or CoT answer in the bracketed template.
pub const TEXT_MAX_TOKENS: u32 = 1024;
/// Default `max_tokens` of a JSON answer.
pub const JSON_MAX_TOKENS: u32 = 512;
/// Default `max_tokens` of a DG-D answer.
pub const DIRECT_MAX_TOKENS: u32 = 512;
/// Default `max_tokens` of a ripeness answer with no items; each item adds
/// [`RIPENESS_TOKENS_PER_ITEM`].
pub const RIPENESS_BASE_TOKENS: u32 = 192;
/// What each ripeness item adds to [`RIPENESS_BASE_TOKENS`].
pub const RIPENESS_TOKENS_PER_ITEM: u32 = 48;

/// The default `max_tokens` of an answer to `variant` in `format`.
///
/// ```
/// use deligrasp_planner::{default_max_tokens, ResponseFormat, Variant};
/// assert_eq!(default_max_tokens(Variant::Dg, ResponseFormat::Text), 1024);
/// assert_eq!(default_max_tokens(Variant::Dg, ResponseFormat::Json), 512);
/// ```
pub fn default_max_tokens(variant: Variant, format: ResponseFormat) -> u32 {
    match (variant, format) {
        (Variant::Direct, _) => DIRECT_MAX_TOKENS,
        (_, ResponseFormat::Json) => JSON_MAX_TOKENS,
        (_, ResponseFormat::Text) => TEXT_MAX_TOKENS,
    }
}

/// The default `max_tokens` of a ripeness answer ranking `items` items.
pub fn ripeness_max_tokens(items: usize) -> u32 {
    let items = u32::try_from(items).unwrap_or(u32::MAX);
    RIPENESS_BASE_TOKENS.saturating_add(RIPENESS_TOKENS_PER_ITEM.saturating_mul(items))
}

/// The most tokens `answer` can take, bounded from above ([`CHARS_PER_TOKEN_BOUND`]).
pub fn tokens_at_most(answer: &str) -> usize {
    answer.chars().count().div_ceil(CHARS_PER_TOKEN_BOUND)
}
