//! `deligrasp objects`: the catalog and its reference estimates.

use clap::Args;

use crate::reference;
use crate::Error;

/// Arguments of `deligrasp objects`.
#[derive(Debug, Args)]
pub struct ObjectsArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Prints the catalog.
pub fn run(args: &ObjectsArgs) -> Result<u8, Error> {
    let objects = deligrasp_core::catalog::all();
    if args.json {
        super::print_json(objects)?;
        return Ok(super::EXIT_OK);
    }
    outln!(
        "{:>2}  {:<28} {:>8} {:>7}  {:>9} {:>5} {:>8}  description",
        "id",
        "name",
        "width_mm",
        "mass_g",
        "est_mass_g",
        "mu",
        "k_n_per_m"
    );
    for o in objects {
        let (m, mu, k) = reference::lookup(&o.name)
            .map_or((f64::NAN, f64::NAN, f64::NAN), |(_, r)| {
                (r.mass_g, r.friction_coefficient, r.k_n_per_m)
            });
        outln!(
            "{:>2}  {:<28} {:>8} {:>7}  {:>10} {:>5} {:>8}  {}",
            o.id,
            o.name,
            o.width_mm,
            o.mass_g,
            m,
            mu,
            k,
            o.description()
        );
    }
    outln!("\nest_* are the paper's GPT-4 estimates, used when no LLM is configured.");
    Ok(super::EXIT_OK)
}
