//! Builds and documents the diffdrive built-in maps.
//!
//! ```text
//! cargo run -p navrl-env --example diffdrive_maps -- rooms-png   # rasterise rooms.src.toml
//! cargo run -p navrl-env --example diffdrive_maps -- pairs       # (re)draw the 300 pairs
//! cargo run -p navrl-env --example diffdrive_maps -- pictures [DIR]  # docs/maps/*.png
//! cargo run -p navrl-env --example diffdrive_maps -- picture MAP OUT  # any map, PNG or SVG
//! ```
//!
//! `pictures` drives a random policy (uniform wheel speeds plus a forward lean, each held
//! for two seconds so the robot wanders rather than jitters) from the first evaluation pairs of every map and
//! draws the trajectories, the final laser scan and all 300 evaluation starts (blue) and
//! targets (red) as faint dots.

use navrl_env::diffdrive::geometry::Vec2;
use navrl_env::diffdrive::render::{Picture, Track};
use navrl_env::diffdrive::task::{format_pairs, generate_eval_pairs};
use navrl_env::diffdrive::{BUILTIN_MAPS, DiffDrive, DiffDriveConfig, Map};
use navrl_env::render::write_atomically;
use navrl_env::{Action, Env};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

type Res = Result<(), Box<dyn std::error::Error>>;

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/maps")
}

fn rooms_png() -> Res {
    let src = data_dir().join("rooms.src.toml");
    let map = Map::load(&src)?;
    let res = 0.05;
    let w = &map.world;
    let b = w.bounds();
    let (nx, ny) = (
        (b.size().x / res).round() as u32,
        (b.size().y / res).round() as u32,
    );
    let mut pixels = Vec::with_capacity((nx * ny) as usize);
    for row in 0..ny {
        for col in 0..nx {
            // Image row 0 is the top of the map.
            let c = b.min
                + Vec2::new(
                    (f64::from(col) + 0.5) * res,
                    (f64::from(ny - 1 - row) + 0.5) * res,
                );
            let blocked = w.inside_solid(c) || w.clearance(c, res / 2.0) < res / 2.0;
            pixels.push(if blocked { 0u8 } else { 254 });
        }
    }
    let img = image::GrayImage::from_raw(nx, ny, pixels).ok_or("bad image size")?;
    let out = data_dir().join("rooms.png");
    write_atomically::<Box<dyn std::error::Error>>(&out, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)?;
        Ok(())
    })?;
    println!("wrote {} ({nx} x {ny})", out.display());
    Ok(())
}

fn pairs() -> Res {
    for name in BUILTIN_MAPS {
        let map = Map::builtin(name)?;
        let pairs = generate_eval_pairs(&map.world).map_err(|e| format!("{name}: {e:?}"))?;
        let out = data_dir().join(format!("{name}.pairs.csv"));
        let text = format_pairs(&pairs);
        write_atomically::<std::io::Error>(&out, |tmp| std::fs::write(tmp, &text))?;
        println!("wrote {} ({} pairs)", out.display(), pairs.len());
    }
    Ok(())
}

const COLORS: [(u8, u8, u8); 4] = [(30, 100, 220), (20, 150, 90), (200, 120, 0), (150, 60, 180)];

fn pictures(dir: &Path) -> Res {
    std::fs::create_dir_all(dir)?;
    for name in BUILTIN_MAPS {
        picture(name, &dir.join(format!("{name}.png")))?;
    }
    Ok(())
}

/// One map (a built-in name or a map file) with random-policy runs, written to `out`.
fn picture(name: &str, out: &Path) -> Res {
    {
        let cfg = DiffDriveConfig {
            map: (*name).to_string(),
            ..DiffDriveConfig::default()
        };
        let max_steps = cfg.max_steps;
        let mut env = DiffDrive::new(cfg)?;
        env.set_noise(false);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut tracks = Vec::new();
        let mut last = None;
        let mut successes = 0;
        for (k, spec) in env.evaluation_pairs()[..COLORS.len()]
            .to_vec()
            .iter()
            .enumerate()
        {
            let (_, info) = env.reset_to(spec);
            let mut poses = vec![info.pose.unwrap()];
            let mut action = [0.0f32; 2];
            let mut crashed = false;
            for t in 0..max_steps {
                if t % 20 == 0 {
                    action = [rng.random_range(-6.39..6.39), rng.random_range(-6.39..6.39)];
                    // Lean forward so the wanderer explores instead of spinning on the spot.
                    let bias = rng.random_range(2.0..5.0);
                    action = action.map(|a: f32| (a + bias).clamp(-6.39, 6.39));
                }
                let s = env.step(&Action::Continuous(action.to_vec()));
                poses.push(s.info.pose.unwrap());
                if s.done() {
                    crashed = s.info.labels.contains(navrl_env::diffdrive::COLLISION);
                    successes += usize::from(s.info.success == Some(true));
                    break;
                }
            }
            tracks.push(Track {
                poses,
                target: Some(spec.target),
                color: COLORS[k],
                crashed,
                states: Vec::new(),
            });
            last = Some((
                env.pose(),
                env.beam_angles().to_vec(),
                env.ranges().to_vec(),
            ));
        }
        let map = env.map().clone();
        let mut pic = Picture::new(
            &map.world,
            format!(
                "{name}: {}",
                map.description.split(": ").last().unwrap_or("")
            ),
        );
        let size = map.world.bounds().size();
        pic.pixels_per_metre = 640.0 / size.x.max(size.y);
        pic.note =
            "random-policy runs toward red targets (x: crash); dots: the 300 evaluation pairs"
                .into();
        pic.tracks = tracks;
        if let Some((pose, angles, ranges)) = last {
            pic.robot = Some(pose);
            pic.beams = angles.into_iter().zip(ranges).collect();
        }
        for p in env.evaluation_pairs() {
            pic.dots
                .push((Vec2::new(p.start.x, p.start.y), (90, 130, 230)));
            pic.dots.push((p.target, (230, 90, 90)));
        }
        pic.write(out)?;
        println!(
            "wrote {} (random policy reached {successes} of {} targets)",
            out.display(),
            COLORS.len()
        );
    }
    Ok(())
}

fn main() -> Res {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("rooms-png") => rooms_png(),
        Some("picture") if args.len() == 3 => picture(&args[1], Path::new(&args[2])),
        Some("pairs") => pairs(),
        Some("pictures") => {
            let dir = args.get(1).map_or_else(
                || Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/maps"),
                PathBuf::from,
            );
            pictures(&dir)
        }
        _ => Err(
            "usage: diffdrive_maps rooms-png | pairs | pictures [DIR] | picture MAP OUT.png|svg"
                .into(),
        ),
    }
}
