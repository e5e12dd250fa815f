//! `bound send`: publish one message written as JSON.

use crate::schema::Catalog;
use anyhow::{anyhow, Context, Result};
use bound_bus::Lcm;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct SendArgs {
    /// Channel to publish on.
    channel: String,
    /// Type, as package.type (see `bound types`).
    #[arg(long = "type")]
    type_name: String,
    /// The message as a JSON object with every member (as `bound spy --once --json` prints it).
    #[arg(long)]
    json: String,
    /// How many times to send it.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    count: u32,
    /// Pause between sends, seconds.
    #[arg(long, default_value_t = 0.01, value_parser = crate::arg_checks::non_negative, allow_negative_numbers = true)]
    interval: f64,
    /// Also read these .lcm files.
    #[arg(long = "types", value_name = "FILE.lcm")]
    extra: Vec<PathBuf>,
}

pub fn run(url: Option<&str>, args: SendArgs) -> Result<()> {
    let catalog = Catalog::load(&args.extra)?;
    if catalog.schema.get(&args.type_name).is_none() {
        return Err(anyhow!("unknown type '{}': `bound types` lists the known ones", args.type_name));
    }
    let value: serde_json::Value = serde_json::from_str(&args.json).context("--json is not valid JSON")?;
    let bytes = lcm_gen_rs::dynamic::encode(&catalog.schema, &args.type_name, &value)
        .with_context(|| format!("the JSON is not a valid {}", args.type_name))?;
    let lcm = Lcm::from_env(url)?;
    for i in 0..args.count {
        if i > 0 {
            std::thread::sleep(std::time::Duration::from_secs_f64(args.interval.max(0.0)));
        }
        lcm.publish_raw(&args.channel, &bytes)?;
    }
    Ok(())
}
