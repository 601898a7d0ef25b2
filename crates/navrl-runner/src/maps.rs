//! `navrl maps generate --kind rooms|corridors|clutter|hall|mixed --seed S --count N --out DIR
//! [--difficulty D] [--pairs P] [--pictures]`: writes `N` generated worlds
//! ([`navrl_env::diffdrive::generate`]) as ROS `map_server` maps, each `gen-KIND-SEED.yaml`
//! with its `gen-KIND-SEED.pgm` and `gen-KIND-SEED.pairs.csv` (stored start/target pairs, all
//! reachable), for seeds `S, S+1, ..., S+N−1`. Every file is written atomically inside `DIR`;
//! `--pictures` adds `gen-KIND-SEED.png` (the map with its first stored pairs).
//!
//! The folder is a map pool: `environment.map = "DIR"` trains on its maps, and `navrl eval
//! RUN --map DIR/gen-rooms-3.yaml` evaluates on one, its stored pairs in order.

use crate::error::CliError;
use crate::metrics::write_atomic;
use navrl_env::diffdrive::Vec2;
use navrl_env::diffdrive::generate::{Kind, generate};
use navrl_env::diffdrive::render::Picture;
use std::path::{Path, PathBuf};

/// Arguments of `navrl maps`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct MapsArgs {
    /// What to do.
    #[cfg_attr(feature = "clap", command(subcommand))]
    pub which: MapsCommand,
}

/// The `navrl maps` subcommands.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Subcommand))]
pub enum MapsCommand {
    /// Write generated worlds (ROS map_server YAML + PGM) with reachable stored pairs.
    Generate(GenerateArgs),
}

/// Arguments of `navrl maps generate`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct GenerateArgs {
    /// rooms, corridors, clutter, hall or mixed.
    #[cfg_attr(feature = "clap", arg(long, default_value = "mixed"))]
    pub kind: String,
    /// The first seed.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0))]
    pub seed: u64,
    /// How many worlds (seeds `seed..seed + count`).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 1))]
    pub count: u64,
    /// Difficulty in [0, 1]: narrowest gap 1.0 m at 0 down to 0.45 m at 1, largest side 6 m up
    /// to 15 m.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 1.0))]
    pub difficulty: f64,
    /// Stored start/target pairs per map.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = navrl_env::diffdrive::task::EVAL_PAIRS))]
    pub pairs: usize,
    /// Also draw each map as STEM.png.
    #[cfg_attr(feature = "clap", arg(long))]
    pub pictures: bool,
    /// Output folder (created).
    #[cfg_attr(feature = "clap", arg(long))]
    pub out: PathBuf,
}

/// Runs `navrl maps ...`.
pub fn run(args: &MapsArgs) -> Result<(), CliError> {
    match &args.which {
        MapsCommand::Generate(a) => generate_maps(a).map(|_| ()),
    }
}

/// Writes the worlds `navrl maps generate` asks for; returns the YAML files written.
pub fn generate_maps(args: &GenerateArgs) -> Result<Vec<PathBuf>, CliError> {
    let kind = Kind::parse(&args.kind).ok_or_else(|| {
        CliError::input(anyhow::anyhow!(
            "--kind {}: expected one of {}",
            args.kind,
            Kind::NAMES.join(", ")
        ))
    })?;
    if !(0.0..=1.0).contains(&args.difficulty) {
        return Err(CliError::input(anyhow::anyhow!(
            "--difficulty must be in [0, 1], got {}",
            args.difficulty
        )));
    }
    if args.count == 0 || args.pairs == 0 {
        return Err(CliError::input(anyhow::anyhow!(
            "--count and --pairs must be at least 1"
        )));
    }
    std::fs::create_dir_all(&args.out)
        .map_err(|e| CliError::input(anyhow::anyhow!("--out {}: {e}", args.out.display())))?;
    let mut written = Vec::new();
    for seed in args.seed..args.seed.saturating_add(args.count) {
        let stem = format!("gen-{}-{seed}", kind.name());
        let g = generate(kind, seed, args.difficulty, args.pairs, &stem)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let at = |ext: &str| args.out.join(format!("{stem}.{ext}"));
        write_atomic(&at("pgm"), &g.pgm)?;
        write_atomic(&at("pairs.csv"), g.pairs_csv.as_bytes())?;
        write_atomic(&at("yaml"), g.yaml.as_bytes())?;
        if args.pictures {
            draw(&g.map, &at("png"))?;
        }
        println!("{}: {}", at("yaml").display(), g.map.description);
        written.push(at("yaml"));
    }
    Ok(written)
}

/// Draws a map with its first 20 stored pairs (blue starts, red targets), 40 px per metre.
fn draw(map: &navrl_env::diffdrive::Map, path: &Path) -> anyhow::Result<()> {
    let mut pic = Picture::new(&map.world, map.name.clone());
    pic.note.clone_from(&map.description);
    pic.pixels_per_metre = 40.0;
    for e in map.stored_pairs.iter().flatten().take(20) {
        pic.dots
            .push((Vec2::new(e.start.x, e.start.y), (40, 90, 200)));
        pic.dots.push((e.target, (200, 40, 40)));
    }
    pic.write(path)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_loadable_maps_with_pairs_inside_out_only() {
        let root = std::env::temp_dir().join(format!("navrl-maps-{}", std::process::id()));
        let out = root.join("gen");
        let args = GenerateArgs {
            kind: "mixed".into(),
            seed: 4,
            count: 2,
            difficulty: 1.0,
            pairs: 12,
            pictures: true,
            out: out.clone(),
        };
        let files = generate_maps(&args).unwrap();
        assert_eq!(files.len(), 2);
        let mut names: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names.len(), 8, "{names:?}");
        assert_eq!(std::fs::read_dir(&root).unwrap().count(), 1);
        for f in &files {
            let m = navrl_env::diffdrive::Map::load(f).unwrap();
            assert_eq!(m.stored_pairs.as_ref().map(Vec::len), Some(12));
        }
        // The same seed writes the same bytes.
        let first = std::fs::read(out.join("gen-mixed-4.pgm")).unwrap();
        generate_maps(&GenerateArgs {
            count: 1,
            pictures: false,
            ..args.clone()
        })
        .unwrap();
        assert_eq!(std::fs::read(out.join("gen-mixed-4.pgm")).unwrap(), first);
        let bad = generate_maps(&GenerateArgs {
            kind: "caves".into(),
            ..args
        })
        .unwrap_err();
        assert_eq!(bad.code(), 2);
        assert!(bad.to_string().contains("caves"), "{bad}");
        std::fs::remove_dir_all(&root).ok();
    }
}
