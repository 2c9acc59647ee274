//! The geometry odometry uses: the simulator's unless flags, config keys or a geometry file
//! (`--geometry FILE.toml`, what `odolab calibrate` writes) say otherwise. Resolved in two
//! steps: [`GeometryChoice::resolve`] reads and checks the file with the other settings (bad
//! input is refused before anything starts), [`GeometryChoice::apply`] fills what was not
//! chosen from the geometry read from the simulator once it is open.

use crate::config::flags::GeometryArgs;
use crate::config::values::{Metres, NoiseK};
use crate::odometry::WheelGeometry;
use crate::sim::Geometry;
use crate::uncertainty::WheelNoise;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A geometry file: any of the three keys (`wheel_radius_left` or `wheel-radius-left`, …).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct GeometryFile {
    pub wheel_radius_left: Option<Metres>,
    pub wheel_radius_right: Option<Metres>,
    pub half_track: Option<Metres>,
    pub noise_k_left: Option<NoiseK>,
    pub noise_k_right: Option<NoiseK>,
}

impl GeometryFile {
    pub fn read(path: &Path) -> anyhow::Result<GeometryFile> {
        super::file::read_keys(
            path,
            "geometry",
            "wheel-radius-left, wheel-radius-right, half-track, noise-k-left, noise-k-right",
        )
    }

    /// The file `calibrate` writes: the geometry (and the error model, when fitted), with a
    /// comment saying where they came from.
    pub fn to_toml(wheels: &WheelGeometry, noise: Option<&WheelNoise>, comment: &str) -> String {
        let comment: String = comment.lines().map(|l| format!("# {l}\n")).collect();
        let noise = noise.map_or(String::new(), |n| {
            format!("noise_k_left = {:e}\nnoise_k_right = {:e}\n", n.k_l, n.k_r)
        });
        format!(
            "{comment}wheel_radius_left = {}\nwheel_radius_right = {}\nhalf_track = {}\n{noise}",
            wheels.wheel_radius_left, wheels.wheel_radius_right, wheels.half_track
        )
    }
}

/// Where one value of the odometry geometry comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum Origin {
    /// What the simulator reports (the default).
    Simulator,
    /// A flag, by its name.
    Setting(&'static str),
    /// A key of a `--config` file (the flag's name without `--`).
    Config { path: PathBuf, key: &'static str },
    /// A `--geometry` file.
    File(PathBuf),
}

impl Origin {
    fn describe(&self) -> String {
        match self {
            Origin::Simulator => "read from the simulator".into(),
            Origin::Setting(flag) => flag.to_string(),
            Origin::Config { path, key } => format!("{key} in --config {}", path.display()),
            Origin::File(path) => format!("--geometry {}", path.display()),
        }
    }
}

/// The values chosen over the simulator's, each with its origin.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GeometryChoice {
    pub wheel_radius_left: Option<(f64, Origin)>,
    pub wheel_radius_right: Option<(f64, Origin)>,
    pub half_track: Option<(f64, Origin)>,
    pub noise_k_left: Option<(f64, Origin)>,
    pub noise_k_right: Option<(f64, Origin)>,
}

impl GeometryChoice {
    /// Flags (the specific radius over `--wheel-radius`) over the file; the file is read and
    /// checked here.
    pub fn resolve(args: &GeometryArgs) -> anyhow::Result<GeometryChoice> {
        let file = match &args.geometry {
            Some(path) => Some((GeometryFile::read(path)?, path.clone())),
            None => None,
        };
        let from_file = |get: fn(&GeometryFile) -> Option<Metres>| {
            file.as_ref()
                .and_then(|(f, path)| get(f).map(|v| (v.0, Origin::File(path.clone()))))
        };
        let flag = |v: Option<Metres>, name: &'static str| v.map(|v| (v.0, Origin::Setting(name)));
        let both = flag(args.wheel_radius, "--wheel-radius");
        let k_file = |get: fn(&GeometryFile) -> Option<NoiseK>| {
            file.as_ref()
                .and_then(|(f, path)| get(f).map(|v| (v.0, Origin::File(path.clone()))))
        };
        let k_flag =
            |v: Option<NoiseK>, name: &'static str| v.map(|v| (v.0, Origin::Setting(name)));
        let k_both = k_flag(args.noise_k, "--noise-k");
        Ok(GeometryChoice {
            wheel_radius_left: flag(args.wheel_radius_left, "--wheel-radius-left")
                .or_else(|| both.clone())
                .or_else(|| from_file(|f| f.wheel_radius_left)),
            wheel_radius_right: flag(args.wheel_radius_right, "--wheel-radius-right")
                .or_else(|| both.clone())
                .or_else(|| from_file(|f| f.wheel_radius_right)),
            half_track: flag(args.half_track, "--half-track")
                .or_else(|| from_file(|f| f.half_track)),
            noise_k_left: k_flag(args.noise_k_left, "--noise-k-left")
                .or_else(|| k_both.clone())
                .or_else(|| k_file(|f| f.noise_k_left)),
            noise_k_right: k_flag(args.noise_k_right, "--noise-k-right")
                .or_else(|| k_both.clone())
                .or_else(|| k_file(|f| f.noise_k_right)),
        })
    }

    /// The values a `--config` file at `path` gave — a setting that is not among the flags
    /// `given` on the command line — name the file as their origin, not the flag.
    pub fn from_config_file(mut self, given: &GeometryArgs, path: &Path) -> GeometryChoice {
        let flag_given = |flag: &str| match flag {
            "--wheel-radius" => given.wheel_radius.is_some(),
            "--wheel-radius-left" => given.wheel_radius_left.is_some(),
            "--wheel-radius-right" => given.wheel_radius_right.is_some(),
            "--half-track" => given.half_track.is_some(),
            "--noise-k" => given.noise_k.is_some(),
            "--noise-k-left" => given.noise_k_left.is_some(),
            "--noise-k-right" => given.noise_k_right.is_some(),
            _ => true,
        };
        for value in [
            &mut self.wheel_radius_left,
            &mut self.wheel_radius_right,
            &mut self.half_track,
            &mut self.noise_k_left,
            &mut self.noise_k_right,
        ] {
            if let Some((_, origin)) = value
                && let Origin::Setting(flag) = *origin
                && !flag_given(flag)
            {
                *origin = Origin::Config {
                    path: path.to_owned(),
                    key: flag.trim_start_matches("--"),
                };
            }
        }
        self
    }

    /// The error model's constants, the defaults where nothing was chosen.
    pub fn noise(&self) -> WheelNoise {
        let d = WheelNoise::default();
        let value = |v: &Option<(f64, Origin)>, default: f64| v.as_ref().map_or(default, |v| v.0);
        WheelNoise {
            k_l: value(&self.noise_k_left, d.k_l),
            k_r: value(&self.noise_k_right, d.k_r),
        }
    }

    /// One line: the error model's constants and where they come from.
    pub fn describe_noise(&self) -> String {
        let n = self.noise();
        let origin = |v: &Option<(f64, Origin)>| {
            v.as_ref()
                .map_or_else(|| "default".to_owned(), |v| v.1.describe())
        };
        format!(
            "k_l = {:e} m ({}), k_r = {:e} m ({})",
            n.k_l,
            origin(&self.noise_k_left),
            n.k_r,
            origin(&self.noise_k_right)
        )
    }

    /// Whether anything differs from what the simulator reports.
    pub fn is_simulator(&self) -> bool {
        self == &GeometryChoice::default()
    }

    /// The geometry odometry uses, the simulator's where nothing was chosen.
    pub fn apply(&self, read: &Geometry) -> WheelGeometry {
        let value = |v: &Option<(f64, Origin)>, default: f64| v.as_ref().map_or(default, |v| v.0);
        WheelGeometry {
            wheel_radius_left: value(&self.wheel_radius_left, read.wheel_radius),
            wheel_radius_right: value(&self.wheel_radius_right, read.wheel_radius),
            half_track: value(&self.half_track, read.half_track),
        }
    }

    /// One line: what odometry uses and where each value comes from (what was read is said
    /// next to it by the callers, with dt).
    pub fn describe(&self, read: &Geometry) -> String {
        let used = self.apply(read);
        if self.is_simulator() {
            return format!(
                "R_l = R_r = {} m, L_half = {} m, as read from the simulator",
                used.wheel_radius_left, used.half_track
            );
        }
        let origin = |v: &Option<(f64, Origin)>| {
            v.as_ref()
                .map_or(Origin::Simulator, |v| v.1.clone())
                .describe()
        };
        format!(
            "R_l = {} m ({}), R_r = {} m ({}), L_half = {} m ({})",
            used.wheel_radius_left,
            origin(&self.wheel_radius_left),
            used.wheel_radius_right,
            origin(&self.wheel_radius_right),
            used.half_track,
            origin(&self.half_track),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    const READ: Geometry = Geometry {
        wheel_radius: 0.0975,
        half_track: 0.1655,
        dt: 0.05,
    };

    fn file(text: &str) -> tempfile::NamedTempFile {
        let mut f = tempfile::Builder::new().suffix(".toml").tempfile().unwrap();
        f.write_all(text.as_bytes()).unwrap();
        f
    }

    #[test]
    fn nothing_chosen_is_the_simulator_geometry() {
        let choice = GeometryChoice::resolve(&GeometryArgs::default()).unwrap();
        assert!(choice.is_simulator());
        assert_eq!(
            choice.apply(&READ),
            WheelGeometry::symmetric(0.0975, 0.1655)
        );
        assert!(
            choice.describe(&READ)
                == "R_l = R_r = 0.0975 m, L_half = 0.1655 m, as read from the simulator"
        );
    }

    #[test]
    fn specific_flags_over_both_over_the_file() {
        let f = file("wheel_radius_left = 0.09\nwheel-radius-right = 0.091\nhalf_track = 0.17\n");
        let args = GeometryArgs {
            geometry: Some(f.path().to_path_buf()),
            wheel_radius: Some(Metres(0.1)),
            wheel_radius_right: Some(Metres(0.2)),
            ..Default::default()
        };
        let choice = GeometryChoice::resolve(&args).unwrap();
        let used = choice.apply(&READ);
        assert_eq!(
            used,
            WheelGeometry {
                wheel_radius_left: 0.1,
                wheel_radius_right: 0.2,
                half_track: 0.17
            }
        );
        let line = choice.describe(&READ);
        assert!(line.contains("R_l = 0.1 m (--wheel-radius)"), "{line}");
        assert!(
            line.contains("R_r = 0.2 m (--wheel-radius-right)"),
            "{line}"
        );
        assert!(line.contains("L_half = 0.17 m (--geometry "), "{line}");
    }

    #[test]
    fn what_calibrate_writes_reads_back() {
        let wheels = WheelGeometry {
            wheel_radius_left: 0.097_481_234_5,
            wheel_radius_right: 0.097_518_765_5,
            half_track: 0.168_912_3,
        };
        let noise = WheelNoise {
            k_l: 3.5e-6,
            k_r: 4e-6,
        };
        let f = file(&GeometryFile::to_toml(
            &wheels,
            Some(&noise),
            "from a test\nsecond line",
        ));
        let args = GeometryArgs {
            geometry: Some(f.path().to_path_buf()),
            ..Default::default()
        };
        let choice = GeometryChoice::resolve(&args).unwrap();
        assert_eq!(choice.apply(&READ), wheels);
        assert_eq!(choice.noise(), noise);
        // Without a fit, the defaults.
        assert_eq!(GeometryChoice::default().noise(), WheelNoise::default());
    }

    #[test]
    fn bad_files_are_refused_with_the_key() {
        for (text, needle) in [
            (
                "wheel_radius_left = -0.1\n",
                "`wheel-radius-left`: `-0.1` is not positive",
            ),
            ("half_track = 0\n", "`half-track`: `0.0` is not positive"),
            ("wheel_radius = 0.1\n", "unknown key `wheel-radius`"),
            ("half_track = \"wide\"\n", "`half-track`"),
        ] {
            let f = file(text);
            let args = GeometryArgs {
                geometry: Some(f.path().to_path_buf()),
                ..Default::default()
            };
            let err = GeometryChoice::resolve(&args).unwrap_err();
            let msg = format!("{err:#}");
            assert!(
                msg.starts_with("geometry ") && msg.contains(needle) && !msg.contains('\n'),
                "{text:?} → {msg}"
            );
            assert_eq!(crate::error::exit_code_of(&err), 2);
        }
    }
}
