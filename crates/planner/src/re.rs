//! Compiled regular expressions shared by the parsers.

use regex::Regex;
use std::sync::LazyLock;

/// Compiles a pattern that is a compile-time constant of this crate.
///
/// Input text never reaches this function, and the `every_pattern_compiles`
/// test forces every pattern, so the `expect` cannot fire on LLM output.
#[allow(clippy::expect_used)]
pub(crate) fn compile(pattern: &str) -> Regex {
    Regex::new(pattern).expect("static regex pattern must compile")
}

macro_rules! regexes {
    ($($(#[$doc:meta])* $name:ident = $pat:expr;)*) => {
        $($(#[$doc])* pub(crate) static $name: LazyLock<Regex> = LazyLock::new(|| compile($pat));)*
        /// Every pattern, so a test can force them all.
        #[cfg(test)]
        pub(crate) fn all() -> Vec<&'static LazyLock<Regex>> { vec![$(&$name),*] }
    };
}

regexes! {
    /// A decimal number: thousands commas, decimals, exponent.
    NUMBER = r"[-+]?(?:\d{1,3}(?:,\d{3})+(?:\.\d+)?|\d+(?:\.\d+)?|\.\d+)(?:[eE][-+]?\d+)?";
    /// The separator of a range such as `200-300`, `200 – 300` or `200 to 300`.
    RANGE_SEP = r"^\s*(?:-|–|—|~|to\b|and\b)\s*";
    /// A `x 10^3` multiplier after a number.
    TIMES_TEN = r"^\s*[x×*]\s*10\s*\^\s*([-+]?\d+)";
    /// Words meaning a value that is not finite.
    NON_FINITE = r"(?i)\b(?:nan|inf|infinity|infinite|undefined)\b";
    /// Think / reasoning tags of reasoning models.
    THINK_TAG = r"(?i)<\s*(/?)\s*(?:think|thinking|reasoning)\s*>";
    /// Start of the description block, bracketed or as a lone line.
    DESC_START = r"(?im)\\?\[\s*start\s+of\s+(?:the\s+)?description\s*\\?\]|^[ \t>*_#-]*start\s+of\s+(?:the\s+)?description[ \t*_:.]*$";
    /// End of the description block.
    DESC_END = r"(?im)\\?\[\s*end\s+of\s+(?:the\s+)?description\s*\\?\]|^[ \t>*_#-]*end\s+of\s+(?:the\s+)?description[ \t*_:.]*$";
    /// Start of the ripeness ranking block.
    RANK_START = r"(?im)\\?\[\s*start\s+of\s+(?:the\s+)?ranking\s*\\?\]";
    /// End of the ripeness ranking block.
    RANK_END = r"(?im)\\?\[\s*end\s+of\s+(?:the\s+)?ranking\s*\\?\]";
    /// A template placeholder that the model did not replace.
    PLACEHOLDER = r"(?i)\[\s*(?:PNUM|NUM|GRASP_DESCRIPTION|OBJECT_DESCRIPTION|example\s+object|LABELS?|str)\s*:[^\]]*\]|\{\s*(?:CHOICE|PNUM|NUM)\s*:|<str>";
    /// Leading `[optional]` tag.
    OPTIONAL_TAG = r"(?i)^[\[(]\s*optional\s*[\])]\s*:?\s*";
    /// Leading bullet or list number.
    BULLET = r"^(?:[-*•+·‣▪◦–>]+|\d{1,2}[.)])(?:\s+|$)";

    /// CoT: user-specific mass relative to the typical one.
    K_COT_USER = r"(?i)compared\s+to\s+(?:the\s+|a\s+)?typical";
    /// CoT: lighter and heavier example objects.
    K_COT_BOUNDS = r"(?i)more\s+mass\s+than";
    /// CoT: typical mass.
    K_COT_TYPICAL = r"(?i)^typically\b.*?\bmass\b";
    /// Optional force deviation line.
    K_DEVIATION = r"(?i)sets?\s+the\s+force\s+to\s+be|than\s+the\s+default\s+(?:minimum\s+)?(?:grasp(?:ing)?\s+)?force";
    /// Grasp description line.
    K_DESCRIPTION = r"(?i)in\s+accordance\s+with\s+(?:the\s+)?user(?:'s)?\s+instructions?[\s,;:]*(?:this\s+grasp\s+should\s+be\b[\s:]*)?";
    /// "This is / is not a new grasp" (ignored).
    K_NEW_GRASP = r"(?i)\ba\s+new\s+grasp\b";
    /// "Contains multiple grasps" (ignored).
    K_MULTIPLE = r"(?i)\bmultiple\s+grasps?\b";
    /// Weight class.
    K_WEIGHT = r"(?i)object\s+with\s+(.*?)\bweight\b";
    /// Compliance class.
    K_COMPLIANCE = r"(?i)object\s+with\s+(.*?)\bcompliance\b";
    /// Mass estimate.
    K_MASS = r"(?i)\bapproximate(?:ly)?\s+mass\b|\bestimated\s+mass\b|\bmass\s+of\s+approximately\b";
    /// Spring constant.
    K_SPRING = r"(?i)\bspring\s+constant\b";
    /// Friction coefficient.
    K_FRICTION = r"(?i)\bfriction\s+coefficient\b|\bcoefficient\s+of\s+friction\b";
    /// Goal aperture.
    K_GOAL = r"(?i)\bgoal\s+aperture\b";
    /// Slip closure.
    K_CLOSURE = r"(?i)\bclose\s+(?:by\s+)?(?:an\s+)?additional\b|\badditional\s+closure\b";
    /// Slip force increase.
    K_FORCE_INC = r"(?i)\bincrease\s+(?:the\s+)?(?:output\s+|gripper\s+|grasp\s+)?force\s+by\b";
    /// DG-D minimum grasp force.
    K_F_MIN = r"(?i)\bminimum\s+(?:grasp(?:ing)?\s+)?force\b";
    /// Complete / incomplete grasp.
    K_COMPLETE = r"(?i)\b(?:in)?complete\b";

    /// Deviation reason in the template's own sentence order.
    DEV_REASON = r"(?i)\bbecause(?:\s+of)?\s+(.+?)[\s,;]*this\s+grasp\s+sets";
    /// Deviation reason in a free sentence order.
    DEV_REASON_LOOSE = r"(?i)\bbecause(?:\s+of)?\s+(.+?)\s*[.,;]?\s*$";
    /// CoT bounds line in the template's own sentence order.
    COT_BOUNDS = r"(?i)more\s+mass\s+than\s+(.+?)[\s,]+with\s+(?:a\s+)?(?:typical\s+|approximate\s+)?mass\s+of\s+(.+?)[\s,]+and\s+less\s+mass\s+than\s+(.+?)[\s,]+with\s+(?:a\s+)?(?:typical\s+|approximate\s+)?mass\s+of\s+(.+)$";
    /// CoT user line: what the user specified.
    COT_USER_SPEC = r"(?i)specified\s+that\s+(.+?)[\s,;]*compared\s+to";
    /// `mass of` / `mass is` before the final number.
    MASS_OF = r"(?i)\bmass\b(?:\s+(?:of|is))?";

    /// Ripeness: ranking line.
    RANK_ORDER = r"(?i)ripest\s+to\s+least\s+ripe\s*:?\s*(.*)$";
    /// Ripeness: days line.
    RANK_DAYS = r"(?i)^item\s+(.+?)\s+should\s+be\s+eaten\s+in\s+(.+)$";
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_pattern_compiles() {
        for re in super::all() {
            let _ = re.as_str();
        }
    }
}
