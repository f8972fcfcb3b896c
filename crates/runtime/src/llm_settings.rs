//! The LLM settings `plan`, `grasp` and `ripeness` (and Python's `plan`) take beside the
//! config, merged onto its `[planner]` (a setting given wins over the file), so a local
//! server works without a config file. With the `clap` feature they are the CLI's flags
//! too, of the same names (`--llm-base-url`, ...), as Python's keywords are.

use deligrasp_planner::{JsonMode, ResponseFormat};

use crate::planning::PlannerConfig;
use crate::Error;

/// Where the LLM is and how to ask it.
#[derive(Debug, Clone, Default)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[cfg_attr(
    feature = "clap",
    command(next_help_heading = "LLM (flags win over the config's [planner])")
)]
pub struct LlmSettings {
    /// Base URL of an OpenAI-compatible API: llama.cpp http://127.0.0.1:8080/v1, Ollama
    /// http://127.0.0.1:11434/v1, vLLM http://127.0.0.1:8000/v1 [default: config
    /// planner.base_url; unset: no LLM]
    #[cfg_attr(feature = "clap", arg(long, value_name = "URL"))]
    pub llm_base_url: Option<String>,

    /// Model name, as the server lists it (GET /models; one it does not list is
    /// refused) [default: config planner.model]
    #[cfg_attr(feature = "clap", arg(long, value_name = "M"))]
    pub model: Option<String>,

    /// Environment variable holding the API key, if the server wants one (the key is
    /// never printed) [default: config planner.api_key_env, OPENAI_API_KEY]
    #[cfg_attr(feature = "clap", arg(long, value_name = "VAR"))]
    pub api_key_env: Option<String>,

    /// Sampling temperature, 0 to 2 [default: config planner.temperature, 0.7]
    #[cfg_attr(
        feature = "clap",
        arg(long, value_name = "T", allow_hyphen_values = true)
    )]
    pub temperature: Option<f64>,

    /// How a JSON answer's schema is sent: auto (ask the server once, remember its
    /// answer), json_schema, json_object, or prompt (no response_format) [default:
    /// config planner.json_mode, auto]
    #[cfg_attr(feature = "clap", arg(long, value_name = "MODE", value_parser = parse_json_mode))]
    pub json_mode: Option<JsonMode>,

    /// Most tokens an answer may take [default: config planner.max_tokens, else per
    /// prompt: 1024 for text, 512 for JSON and dg-direct, 192 + 48 per ripeness item]
    #[cfg_attr(
        feature = "clap",
        arg(long, value_name = "N", allow_hyphen_values = true)
    )]
    pub max_tokens: Option<u32>,

    /// Timeout of one LLM request, s [default: config planner.timeout_s, 60]
    #[cfg_attr(
        feature = "clap",
        arg(long, value_name = "S", allow_hyphen_values = true)
    )]
    pub llm_timeout_s: Option<f64>,
}

/// What answer to ask for, and how many (`plan` and `grasp`).
#[derive(Debug, Clone, Default)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[cfg_attr(
    feature = "clap",
    command(next_help_heading = "LLM (flags win over the config's [planner])")
)]
pub struct AnswerSettings {
    /// Answer format: text (the bracketed template) or json [default: config
    /// planner.format, text]
    #[cfg_attr(feature = "clap", arg(long, value_name = "F", value_parser = parse_format))]
    pub format: Option<ResponseFormat>,

    /// Answers to combine (mode of each estimate; at least half must be valid) [default:
    /// config planner.samples, 1]
    #[cfg_attr(
        feature = "clap",
        arg(long, value_name = "N", allow_hyphen_values = true)
    )]
    pub samples: Option<u32>,
}

#[cfg(feature = "clap")]
fn parse_json_mode(s: &str) -> Result<JsonMode, String> {
    s.parse()
}

#[cfg(feature = "clap")]
fn parse_format(s: &str) -> Result<ResponseFormat, String> {
    s.parse()
}

impl LlmSettings {
    /// Sets the `[planner]` fields given here, then checks the section.
    ///
    /// # Errors
    /// A value out of range, naming its `planner.` field.
    pub fn apply(&self, p: &mut PlannerConfig) -> Result<(), Error> {
        if let Some(url) = &self.llm_base_url {
            p.base_url = Some(url.clone());
        }
        if let Some(m) = &self.model {
            p.model = m.clone();
        }
        if let Some(v) = &self.api_key_env {
            p.api_key_env = v.clone();
        }
        if let Some(t) = self.temperature {
            p.temperature = t;
        }
        if let Some(m) = self.json_mode {
            p.json_mode = m;
        }
        if let Some(t) = self.max_tokens {
            p.max_tokens = Some(t);
        }
        if let Some(t) = self.llm_timeout_s {
            p.timeout_s = t;
        }
        p.validate()?;
        Ok(())
    }
}

impl AnswerSettings {
    /// Sets the `[planner]` fields given here, then checks the section.
    ///
    /// # Errors
    /// A value out of range, naming its `planner.` field.
    pub fn apply(&self, p: &mut PlannerConfig) -> Result<(), Error> {
        if let Some(f) = self.format {
            p.format = f;
        }
        if let Some(n) = self.samples {
            p.samples = n;
        }
        p.validate()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_win_over_the_file_and_are_checked() {
        let mut p = PlannerConfig {
            model: "from-file".into(),
            temperature: 0.2,
            ..PlannerConfig::default()
        };
        let flags = LlmSettings {
            llm_base_url: Some("http://127.0.0.1:8080/v1".into()),
            model: Some("smollm2".into()),
            json_mode: Some(JsonMode::JsonObject),
            max_tokens: Some(300),
            ..LlmSettings::default()
        };
        flags.apply(&mut p).unwrap();
        assert_eq!(p.model, "smollm2");
        assert_eq!(
            p.temperature, 0.2,
            "a flag not given leaves the file's value"
        );
        assert_eq!(p.json_mode, JsonMode::JsonObject);
        assert_eq!(p.max_tokens, Some(300));
        let hot = LlmSettings {
            temperature: Some(3.0),
            ..LlmSettings::default()
        };
        let err = hot.apply(&mut p).unwrap_err().to_string();
        assert!(err.contains("planner.temperature"), "{err}");
        let none = LlmSettings {
            max_tokens: Some(0),
            ..LlmSettings::default()
        };
        let err = none
            .apply(&mut PlannerConfig::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("planner.max_tokens"), "{err}");
    }
}
