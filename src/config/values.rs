//! The numbers a setting accepts, each defined once: the same type parses a flag (clap's
//! `value_parser`) and a config-file key (serde), with the same rule and the same message.

use crate::steering::SPEED_RANGE;
use serde::de::{self, Deserializer, Visitor};
use serde::{Deserialize, Serialize, Serializer};
use std::fmt;
use std::marker::PhantomData;

/// A number with a rule: what it accepts (for messages) and the check.
pub trait Checked: Sized + Copy {
    /// What is accepted, as the messages say it ("a finite decimal number").
    const ACCEPTED: &'static str;
    /// Why `v` is refused ("is not positive"), if it is.
    fn refuse(v: f64) -> Option<&'static str>;
    fn wrap(v: f64) -> Self;
    fn get(self) -> f64;

    /// `v` if the rule accepts it, else the message naming it and what is accepted.
    fn check(v: f64) -> Result<Self, String> {
        match Self::refuse(v) {
            None => Ok(Self::wrap(v)),
            Some(why) => Err(format!("`{v:?}` {why}; accepted: {}", Self::ACCEPTED)),
        }
    }

    /// The flag's parser.
    fn parse(s: &str) -> Result<Self, String> {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| format!("`{s}` is not a number; accepted: {}", Self::ACCEPTED))?;
        Self::check(v)
    }
}

/// Defines a checked number type: `name`, what it accepts, and why a value is refused.
macro_rules! checked_number {
    ($(#[$doc:meta])* $name:ident, $accepted:expr, |$v:ident| $refuse:expr) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
        pub struct $name(pub f64);

        impl Checked for $name {
            const ACCEPTED: &'static str = $accepted;
            fn refuse($v: f64) -> Option<&'static str> {
                $refuse
            }
            fn wrap(v: f64) -> Self {
                Self(v)
            }
            fn get(self) -> f64 {
                self.0
            }
        }

        impl std::str::FromStr for $name {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                <Self as Checked>::parse(s)
            }
        }

        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                d.deserialize_f64(CheckedVisitor::<$name>(PhantomData))
            }
        }

        impl Serialize for $name {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_f64(self.0)
            }
        }
    };
}

fn not_finite(v: f64) -> Option<&'static str> {
    (!v.is_finite()).then_some("is not finite")
}

fn not_positive(v: f64) -> Option<&'static str> {
    not_finite(v).or((v <= 0.0).then_some("is not positive"))
}

checked_number!(
    /// Any finite number (ROT_DEG, TX, TY).
    Finite,
    "a finite decimal number",
    |v| not_finite(v)
);

checked_number!(
    /// A duration in seconds, > 0.
    Seconds,
    "a finite number of seconds > 0",
    |v| not_positive(v)
);

checked_number!(
    /// A length of the robot (a wheel radius, the half-track), metres, > 0.
    Metres,
    "a finite number of metres > 0",
    |v| not_positive(v)
);

checked_number!(
    /// k of the per-wheel error model: variance of a wheel's travel per metre, metres, 0 to 1.
    NoiseK,
    "a variance per metre travelled, in metres, from 0 to 1",
    |v| not_finite(v).or((!(0.0..=1.0).contains(&v)).then_some("is out of range"))
);

/// The fastest wheel speed a drive accepts, rad/s (the P3DX's wheels top out near 12).
pub const MAX_WHEEL_SPEED: f64 = 20.0;

checked_number!(
    /// A commanded wheel speed, rad/s: > 0, at most 20.
    WheelSpeed,
    "a wheel speed in rad/s > 0 and at most 20",
    |v| not_positive(v).or((v > MAX_WHEEL_SPEED).then_some("is too fast"))
);

checked_number!(
    /// A pace, sim seconds per wall-clock second.
    Speed,
    "a factor from 0.001 to 10000 (1 = real time)",
    |v| not_positive(v).or((v < SPEED_RANGE.0 || v > SPEED_RANGE.1).then_some("is out of range"))
);

/// The longest accepted `--sim-timeout`, seconds (a day).
pub const MAX_TIMEOUT_S: f64 = 86_400.0;

checked_number!(
    /// How long to wait for a simulator, seconds: > 0, at most a day.
    Timeout,
    "a number of seconds > 0 and at most 86400",
    |v| not_positive(v).or((v > MAX_TIMEOUT_S).then_some("is too long"))
);

/// The longest accepted `--sim-queue-window`, seconds.
pub const MAX_QUEUE_WINDOW_S: f64 = 1.0;

checked_number!(
    /// CoppeliaSim's request window before each step (`sim.setThreadSwitchTiming`), seconds:
    /// > 0 (0 tells the add-on never to leave its request loop, so it would stop stepping),
    /// at most 1.
    QueueWindow,
    "a number of seconds > 0 and at most 1 (CoppeliaSim's default is 0.002)",
    |v| not_positive(v).or((v > MAX_QUEUE_WINDOW_S).then_some("is too long"))
);

/// A noise seed: a whole number that fits in 64 bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(transparent)]
pub struct Seed(pub u64);

impl Seed {
    const ACCEPTED: &'static str = "a whole number from 0 to 18446744073709551615";

    pub fn parse(s: &str) -> Result<Seed, String> {
        s.trim()
            .parse()
            .map(Seed)
            .map_err(|_| format!("`{s}` is not a seed; accepted: {}", Self::ACCEPTED))
    }
}

impl<'de> Deserialize<'de> for Seed {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct SeedVisitor;
        impl Visitor<'_> for SeedVisitor {
            type Value = Seed;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str(Seed::ACCEPTED)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Seed, E> {
                Ok(Seed(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Seed, E> {
                u64::try_from(v).map(Seed).map_err(|_| {
                    E::custom(format!("`{v}` is not a seed; accepted: {}", Seed::ACCEPTED))
                })
            }
        }
        d.deserialize_u64(SeedVisitor)
    }
}

/// A tab of the layout, as its number in the tab bar (1 = "1 ODO vs GT" …); kept 0-based. The
/// one after the five is `--compare`'s "Compare".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Tab(pub usize);

impl Tab {
    /// "Compare", the tab `run --compare` adds after the five.
    pub const COMPARE: Tab = Tab(crate::viz::blueprint::TAB_NAMES.len());

    pub fn parse(s: &str) -> Result<Tab, String> {
        let names = crate::viz::blueprint::TAB_NAMES;
        match s.trim().parse::<usize>() {
            Ok(n) if (1..=names.len() + 1).contains(&n) => Ok(Tab(n - 1)),
            _ => Err(format!(
                "`{s}` is not a tab; accepted: 1 to {} ({}), or {} (Compare, with --compare)",
                names.len(),
                names.join(", "),
                names.len() + 1
            )),
        }
    }
}

impl Serialize for Tab {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u64(self.0 as u64 + 1)
    }
}

impl<'de> Deserialize<'de> for Tab {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        // A number in the file, as on the command line: one rule, one message.
        let n = u64::deserialize(d)?;
        Tab::parse(&n.to_string()).map_err(de::Error::custom)
    }
}

/// `--web-history`: how much of the lesson the stream keeps for late joiners, as rerun's own
/// memory limits are written ("512MB", "2GiB", "unlimited"; "0" keeps no steps).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HistorySize(pub u64);

impl HistorySize {
    pub fn parse(s: &str) -> Result<HistorySize, String> {
        let refuse = || {
            format!(
                "`{s}` is not a size; accepted: a size with its unit, e.g. 512MB, 2GB, 1.5GiB, \
                 or unlimited"
            )
        };
        if s.trim().ends_with('%') {
            return Err(refuse());
        }
        rerun::MemoryLimit::parse(s.trim())
            .map(|limit| HistorySize(limit.as_bytes()))
            .map_err(|_| refuse())
    }

    pub fn limit(self) -> rerun::MemoryLimit {
        if self.0 == u64::MAX {
            rerun::MemoryLimit::UNLIMITED
        } else {
            rerun::MemoryLimit::from_bytes(self.0)
        }
    }
}

impl Serialize for HistorySize {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.0 == u64::MAX {
            s.serialize_str("unlimited")
        } else {
            s.serialize_str(&format!("{}B", self.0))
        }
    }
}

impl<'de> Deserialize<'de> for HistorySize {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        HistorySize::parse(&text).map_err(de::Error::custom)
    }
}

/// Where CoppeliaSim's ZMQ Remote API listens: `tcp://HOST:PORT`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(transparent)]
pub struct SimUrl(pub String);

impl SimUrl {
    pub fn parse(s: &str) -> Result<SimUrl, String> {
        crate::coppelia::check_endpoint(s.trim(), false).map(SimUrl)
    }
}

impl<'de> Deserialize<'de> for SimUrl {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        SimUrl::parse(&s).map_err(de::Error::custom)
    }
}

/// Accepts any number from a config file (integers too: `duration = 10`), checked by `T`.
struct CheckedVisitor<T>(PhantomData<T>);

impl<T: Checked> Visitor<'_> for CheckedVisitor<T> {
    type Value = T;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(T::ACCEPTED)
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<T, E> {
        T::check(v).map_err(E::custom)
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<T, E> {
        self.visit_f64(v as f64)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<T, E> {
        self.visit_f64(v as f64)
    }
}

/// A value of a clap `ValueEnum` (integrator, input, sim, drive) from a config file: the same
/// names the flag accepts.
pub fn value_enum<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
where
    D: Deserializer<'de>,
    T: clap::ValueEnum,
{
    struct NameVisitor<T>(PhantomData<T>);
    impl<T: clap::ValueEnum> Visitor<'_> for NameVisitor<T> {
        type Value = T;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            write!(f, "one of {}", names::<T>())
        }
        fn visit_str<E: de::Error>(self, s: &str) -> Result<T, E> {
            T::from_str(s, false).map_err(|_| {
                E::custom(format!(
                    "`{s}` is not accepted; accepted: one of {}",
                    names::<T>()
                ))
            })
        }
    }
    d.deserialize_str(NameVisitor(PhantomData)).map(Some)
}

/// The names a `ValueEnum` accepts, comma-separated.
pub fn names<T: clap::ValueEnum>() -> String {
    T::value_variants()
        .iter()
        .filter_map(|v| v.to_possible_value())
        .map(|p| p.get_name().to_owned())
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_and_files_share_one_rule_and_one_message() {
        assert_eq!(Finite::parse("-2.5"), Ok(Finite(-2.5)));
        for bad in ["nan", "NaN", "inf", "-inf", "abc", ""] {
            assert!(Finite::parse(bad).is_err(), "{bad}");
        }
        assert!(Seconds::parse("0").is_err());
        assert_eq!(Seconds::parse("12.5"), Ok(Seconds(12.5)));
        assert_eq!(
            Seconds::parse("-5").unwrap_err(),
            "`-5.0` is not positive; accepted: a finite number of seconds > 0"
        );
        // The same message from a file (through serde) as from the flag.
        let from_file: Result<Seconds, _> = toml::Value::Float(-5.0).try_into();
        assert!(
            from_file
                .unwrap_err()
                .to_string()
                .contains("`-5.0` is not positive; accepted: a finite number of seconds > 0")
        );
        // Integers are numbers too.
        let ten: Seconds = toml::Value::Integer(10).try_into().unwrap();
        assert_eq!(ten, Seconds(10.0));
    }

    #[test]
    fn speeds_outside_the_range_are_refused_not_slept_on() {
        for bad in ["5e-324", "1e-300", "1e-9", "0", "-1", "1e5", "inf"] {
            assert!(Speed::parse(bad).is_err(), "{bad}");
        }
        for good in ["0.001", "0.5", "1", "4", "10000"] {
            assert!(Speed::parse(good).is_ok(), "{good}");
        }
        assert!(Timeout::parse("86400").is_ok());
        assert!(Timeout::parse("86401").is_err());
    }
}
