//! The settings the runtime's messages name (`<width_mm>`, see
//! [`deligrasp_core::settings`]) spelled as this CLI's flags, where every error and
//! warning is shown.

/// The flag of setting `name`: its name in kebab case, but for the two estimates whose
/// flags are short (`--mu`, `--k`); `None` for a word that is not a setting.
fn flag(name: &str) -> Option<String> {
    deligrasp_core::settings::NAMES
        .contains(&name)
        .then(|| match name {
            "friction_coefficient" => "--mu".to_string(),
            "k_n_per_m" => "--k".to_string(),
            other => format!("--{}", other.replace('_', "-")),
        })
}

/// `message` with the settings it names spelled as flags (`<width_mm>=W`: `--width-mm=W`).
pub(crate) fn spelled(message: &str) -> String {
    deligrasp_core::settings::spell(message, flag)
}

/// A JSON document's `warnings`, each [`spelled`].
pub(crate) fn spell_warnings(doc: &mut serde_json::Value) {
    crate::planning::spell_warnings(doc, spelled);
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    use super::*;

    #[test]
    fn every_flag_a_message_can_name_is_a_flag_of_some_subcommand() {
        let cli = super::super::Cli::command();
        for setting in deligrasp_core::settings::NAMES {
            let flag = flag(setting).unwrap();
            let long = flag.trim_start_matches("--");
            let known = cli.get_subcommands().any(|sub| {
                sub.get_arguments().any(|a| {
                    a.get_long() == Some(long)
                        || a.get_all_aliases().is_some_and(|v| v.contains(&long))
                })
            });
            assert!(known, "{setting}: {flag} is no flag of deligrasp");
        }
        assert_eq!(
            spelled("give <mass_g>=M <friction_coefficient>=MU <k_n_per_m>=K, not <think>"),
            "give --mass-g=M --mu=MU --k=K, not <think>"
        );
    }
}
