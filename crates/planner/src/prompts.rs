//! The prompt templates and their rendering.

use std::fmt::Write as _;

/// Which prompt to send.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PromptVariant {
    /// The DeliGrasp descriptor ("thinker"): mass, friction, stiffness, apertures.
    Descriptor,
    /// The descriptor with chain-of-thought mass comparisons.
    DescriptorCot,
    /// The DG-D ablation: minimum force, force step and closure step directly.
    Direct,
    /// Rank items of one kind by measured stiffness and estimate days to eating.
    Ripeness,
}

impl PromptVariant {
    /// Every variant.
    pub const ALL: [PromptVariant; 4] = [
        PromptVariant::Descriptor,
        PromptVariant::DescriptorCot,
        PromptVariant::Direct,
        PromptVariant::Ripeness,
    ];

    /// The raw template text, with `{{name}}` placeholders.
    pub fn template(self) -> &'static str {
        match self {
            PromptVariant::Descriptor => include_str!("../../../prompts/descriptor.txt"),
            PromptVariant::DescriptorCot => include_str!("../../../prompts/descriptor_cot.txt"),
            PromptVariant::Direct => include_str!("../../../prompts/direct.txt"),
            PromptVariant::Ripeness => include_str!("../../../prompts/ripeness.txt"),
        }
    }

    /// A short stable name, e.g. for cache keys and logs.
    pub fn name(self) -> &'static str {
        match self {
            PromptVariant::Descriptor => "descriptor",
            PromptVariant::DescriptorCot => "descriptor_cot",
            PromptVariant::Direct => "direct",
            PromptVariant::Ripeness => "ripeness",
        }
    }
}

/// One measured item for the ripeness prompt.
#[derive(Debug, Clone, PartialEq)]
pub struct StiffnessMeasurement {
    /// The item's label, e.g. "k1" or "avocado 2".
    pub label: String,
    /// Its measured spring constant in N/m.
    pub k_n_per_m: f64,
}

/// The values substituted into a template.
///
/// Gripper limits default to the MAGPIE gripper (0.15-16 N, 1-105 mm).
#[derive(Debug, Clone, PartialEq)]
pub struct PromptInputs {
    /// `{{verb}}`: the grasp verb, e.g. "pick".
    pub verb: Option<String>,
    /// `{{object}}`: the object description, e.g. "paper cup filled with water".
    pub object: Option<String>,
    /// `{{width_mm}}`: the object's width across the closing axis, mm.
    pub width_mm: Option<f64>,
    /// `{{min_force_n}}`: the gripper's smallest output force, N.
    pub min_force_n: f64,
    /// `{{max_force_n}}`: the gripper's largest output force, N.
    pub max_force_n: f64,
    /// `{{min_aperture_mm}}`: the gripper's smallest aperture, mm.
    pub min_aperture_mm: f64,
    /// `{{max_aperture_mm}}`: the gripper's largest aperture, mm.
    pub max_aperture_mm: f64,
    /// `{{item_kind}}`: what the ripeness items are, plural, e.g. "avocados".
    pub item_kind: Option<String>,
    /// `{{measurements}}`: the ripeness items, one line each.
    pub measurements: Vec<StiffnessMeasurement>,
}

impl Default for PromptInputs {
    fn default() -> Self {
        PromptInputs {
            verb: None,
            object: None,
            width_mm: None,
            min_force_n: 0.15,
            max_force_n: 16.0,
            min_aperture_mm: 1.0,
            max_aperture_mm: 105.0,
            item_kind: None,
            measurements: Vec::new(),
        }
    }
}

impl PromptInputs {
    /// Inputs for a grasp prompt (`descriptor`, `descriptor_cot`, `direct`).
    pub fn grasp(verb: &str, object: &str, width_mm: f64) -> Self {
        PromptInputs {
            verb: Some(verb.to_string()),
            object: Some(object.to_string()),
            width_mm: Some(width_mm),
            ..PromptInputs::default()
        }
    }

    /// Inputs for the `ripeness` prompt.
    pub fn ripeness(item_kind: &str, measurements: Vec<StiffnessMeasurement>) -> Self {
        PromptInputs {
            item_kind: Some(item_kind.to_string()),
            measurements,
            ..PromptInputs::default()
        }
    }
}

/// Why a template could not be rendered.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// The template names a placeholder this crate does not know.
    #[error("unknown placeholder {{{{{0}}}}} in the template")]
    UnknownPlaceholder(String),
    /// The template needs an input that was not given.
    #[error("missing input for placeholder {{{{{0}}}}}")]
    MissingInput(&'static str),
    /// A `{{` without its `}}`.
    #[error("unclosed placeholder at byte {0} of the template")]
    Unclosed(usize),
    /// A number input is NaN, infinite or negative.
    #[error("invalid value {value} for placeholder {{{{{name}}}}}")]
    InvalidNumber {
        /// The placeholder.
        name: &'static str,
        /// The value given.
        value: f64,
    },
}

/// Flattens user text to one line without brackets or braces, so an object
/// description cannot forge template lines, markers or placeholders.
fn sanitise(s: &str) -> String {
    s.split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .chars()
        .map(|c| match c {
            '[' | '{' => '(',
            ']' | '}' => ')',
            _ => c,
        })
        .collect()
}

fn number(name: &'static str, v: f64) -> Result<String, RenderError> {
    if v.is_finite() && v >= 0.0 {
        Ok(format!("{v}"))
    } else {
        Err(RenderError::InvalidNumber { name, value: v })
    }
}

fn value(name: &str, inputs: &PromptInputs) -> Result<String, RenderError> {
    let text = |n: &'static str, v: &Option<String>| match v.as_deref().map(sanitise) {
        Some(s) if !s.is_empty() => Ok(s),
        _ => Err(RenderError::MissingInput(n)),
    };
    match name {
        "verb" => text("verb", &inputs.verb),
        "object" => text("object", &inputs.object),
        "item_kind" => text("item_kind", &inputs.item_kind),
        "width_mm" => number(
            "width_mm",
            inputs
                .width_mm
                .ok_or(RenderError::MissingInput("width_mm"))?,
        ),
        "min_force_n" => number("min_force_n", inputs.min_force_n),
        "max_force_n" => number("max_force_n", inputs.max_force_n),
        "min_aperture_mm" => number("min_aperture_mm", inputs.min_aperture_mm),
        "max_aperture_mm" => number("max_aperture_mm", inputs.max_aperture_mm),
        "measurements" => {
            if inputs.measurements.is_empty() {
                return Err(RenderError::MissingInput("measurements"));
            }
            let mut out = String::new();
            for (i, m) in inputs.measurements.iter().enumerate() {
                if i > 0 {
                    out.push('\n');
                }
                let k = number("measurements", m.k_n_per_m)?;
                let _ = write!(out, "- {}: {k} N/m", sanitise(&m.label));
            }
            Ok(out)
        }
        other => Err(RenderError::UnknownPlaceholder(other.to_string())),
    }
}

/// Fills a template's `{{name}}` placeholders from `inputs`.
///
/// # Errors
/// [`RenderError`] for an unknown placeholder, a missing input, an unclosed
/// `{{`, or a non-finite or negative number.
///
/// # Example
/// ```
/// use deligrasp_planner::{render, PromptInputs, PromptVariant};
/// let prompt = render(PromptVariant::Descriptor, &PromptInputs::grasp("pick", "raspberry", 20.0))?;
/// assert!(prompt.contains("pick the object \"raspberry\""));
/// assert!(prompt.contains("[start of description]"));
/// # Ok::<(), deligrasp_planner::RenderError>(())
/// ```
pub fn render(variant: PromptVariant, inputs: &PromptInputs) -> Result<String, RenderError> {
    render_str(variant.template(), inputs)
}

/// Fills an arbitrary template; see [`render`].
///
/// # Errors
/// As [`render`].
pub fn render_str(template: &str, inputs: &PromptInputs) -> Result<String, RenderError> {
    let mut out = String::with_capacity(template.len() + 256);
    let mut rest = template;
    while let Some(open) = rest.find("{{") {
        out.push_str(rest.get(..open).unwrap_or(""));
        let after = rest.get(open + 2..).unwrap_or("");
        let Some(close) = after.find("}}") else {
            return Err(RenderError::Unclosed(template.len() - rest.len() + open));
        };
        let name = after.get(..close).unwrap_or("").trim();
        out.push_str(&value(name, inputs)?);
        rest = after.get(close + 2..).unwrap_or("");
    }
    out.push_str(rest);
    Ok(out)
}
