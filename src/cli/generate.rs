//! `rescue-sim generate`: a scenario of a generated family, written as a map and a TOML file.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use rescue_sim::generate::family::{self, Family};

#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// Family: corridor, rooms, warehouse, crowd or dead-end.
    #[arg(value_parser = |s: &str| s.parse::<Family>())]
    pub kind: Family,
    /// Seed of the floor and the layout.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of robots (as many victims).
    #[arg(long, default_value_t = 4)]
    pub robots: usize,
    /// Folder to write `<name>.txt` and `<name>.toml` into (created if missing).
    #[arg(short = 'o', long = "out", default_value = ".")]
    pub out: PathBuf,
    /// A team that does not know the building (`[knowledge] prior = "none"`): it explores and
    /// finds the victims by sensing (docs/exploration.md).
    #[arg(long, conflicts_with = "damage")]
    pub explore: bool,
    /// A damaged building explored from its floor plan: the map gets rubble and fallen walls,
    /// and `<name>.prior.txt`, the floor as it was, is the team's prior (`[knowledge]`).
    #[arg(long)]
    pub damage: bool,
}

pub fn generate(a: GenerateArgs) -> anyhow::Result<ExitCode> {
    let explore = match (a.explore, a.damage) {
        (_, true) => Some(family::Explore::Damaged),
        (true, false) => Some(family::Explore::Unknown),
        (false, false) => None,
    };
    let made = match explore {
        None => family::generate(a.kind, a.seed, a.robots),
        Some(x) => family::generate_exploring(a.kind, a.seed, a.robots, x),
    };
    let g = match made {
        Ok(g) => g,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    // What is written must load: validate before writing.
    g.scenario()
        .with_context(|| format!("generated scenario {} is invalid", g.name))?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create the folder", a.out.display()))?;
    let map = a.out.join(&g.map_file);
    let toml = a.out.join(format!("{}.toml", g.name));
    std::fs::write(&map, &g.map_text)
        .with_context(|| format!("{}: cannot write", map.display()))?;
    std::fs::write(&toml, &g.toml).with_context(|| format!("{}: cannot write", toml.display()))?;
    if let Some((file, text)) = &g.prior {
        let prior = a.out.join(file);
        std::fs::write(&prior, text)
            .with_context(|| format!("{}: cannot write", prior.display()))?;
    }
    println!("{}", toml.display());
    Ok(ExitCode::SUCCESS)
}
