//! The settings the runtime's messages name (`<width_mm>`, see
//! [`deligrasp_core::settings`]) spelled as this CLI's flags, where every error and
//! warning is shown.

/// Setting name -> flag. A setting of another name stays as written.
const FLAGS: [(&str, &str); 22] = [
    ("mass_g", "--mass-g"),
    ("friction_coefficient", "--mu"),
    ("k_n_per_m", "--k"),
    ("dx_mm", "--dx-mm"),
    ("width_mm", "--width-mm"),
    ("strategy", "--strategy"),
    ("llm_base_url", "--llm-base-url"),
    ("model", "--model"),
    ("api_key_env", "--api-key-env"),
    ("temperature", "--temperature"),
    ("json_mode", "--json-mode"),
    ("max_tokens", "--max-tokens"),
    ("llm_timeout_s", "--llm-timeout-s"),
    ("format", "--format"),
    ("variant", "--variant"),
    ("samples", "--samples"),
    ("no_cache", "--no-cache"),
    ("refresh", "--refresh"),
    ("log_failure", "--log-failure"),
    ("baud", "--baud"),
    ("link", "--link"),
    ("port", "--port"),
];

/// The flag of setting `name`.
fn flag(name: &str) -> Option<String> {
    FLAGS
        .iter()
        .find(|(setting, _)| *setting == name)
        .map(|(_, flag)| (*flag).to_string())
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
        for (setting, flag) in FLAGS {
            let long = flag.trim_start_matches("--");
            let known = cli.get_subcommands().any(|sub| {
                sub.get_arguments().any(|a| {
                    a.get_long() == Some(long)
                        || a.get_all_aliases().is_some_and(|v| v.contains(&long))
                })
            });
            assert!(known, "{setting}: {flag} is no flag of deligrasp");
        }
        let settings: Vec<&str> = FLAGS.iter().map(|(setting, _)| *setting).collect();
        assert_eq!(
            settings,
            deligrasp_core::settings::NAMES,
            "every setting a message may name has a flag"
        );
        assert_eq!(
            spelled("give <mass_g>=M <friction_coefficient>=MU <k_n_per_m>=K, not <think>"),
            "give --mass-g=M --mu=MU --k=K, not <think>"
        );
    }
}
