//! `--config FILE.toml`: the flags' keys (`rot-deg` or `rot_deg`) in a file, deserialized into the
//! same [`RunArgs`] the flags fill, and merged under the flags that were given.
//!
//! The file deserializes into a `RunArgs` of its own (so its values pass the same checks,
//! `config::values`, as the flags'); the merge is generic (no list of keys): both become JSON
//! objects, the flags that were given (not `null`, not `false`) replace the file's values, and
//! the union deserializes back.

use crate::config::flags::RunArgs;
use crate::error::bad_input;
use serde::de::DeserializeOwned;
use serde_json::Value;
use std::path::Path;

/// The settings of `flags` over those of the file at `path`.
pub fn merged(path: &Path, flags: &RunArgs) -> anyhow::Result<RunArgs> {
    let fail = |what: String| bad_input(format!("config {}: {what}", path.display()));
    let from_file: RunArgs = read_keys(path, "config", &run_keys())?;
    // Both are checked now; merge them as plain values.
    let to_object = |args: &RunArgs| match serde_json::to_value(args) {
        Ok(Value::Object(map)) => Ok(map),
        Ok(_) => unreachable!("RunArgs serializes as an object"),
        Err(e) => Err(fail(format!("cannot merge the settings ({e})"))),
    };
    let mut merged = to_object(&from_file)?;
    for (key, value) in to_object(flags)? {
        if !(value.is_null() || value == Value::Bool(false)) {
            merged.insert(key, value);
        }
    }
    // Not set is absent (the enums' parsers take names, not null).
    merged.retain(|_, value| !value.is_null());
    let mut args: RunArgs = serde_json::from_value(Value::Object(merged))
        .map_err(|e| fail(format!("cannot merge the settings ({e})")))?;
    args.config = flags.config.clone();
    Ok(args)
}

/// A TOML file of settings deserialized into `T`, accepting `rot_deg` as well as the flag
/// spelling `rot-deg` (not both); `what` names the file in messages ("config", "geometry").
/// The values pass `T`'s checks (`config::values`), reported against the file's keys.
pub fn read_keys<T: DeserializeOwned>(path: &Path, what: &str, keys: &str) -> anyhow::Result<T> {
    let shown = path.display();
    let fail = |why: String| bad_input(format!("{what} {shown}: {why}"));
    let text = std::fs::read_to_string(path).map_err(|e| fail(format!("cannot read it ({e})")))?;
    let table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| fail(one_line(e.message())))?;
    let mut normalized = toml::Table::new();
    for (k, v) in table {
        let key = k.replace('_', "-");
        if normalized.insert(key.clone(), v).is_some() {
            return Err(fail(format!(
                "key `{key}` is given twice (as `{k}` and as `{key}`)"
            )));
        }
    }
    serde_path_to_error::deserialize(toml::Value::Table(normalized.clone())).map_err(|e| {
        let mut key = e.path().to_string();
        if key == "." {
            // A key of a flattened struct (`GeometryArgs` in `RunArgs`): serde buffers those and
            // loses their path, so find the key that fails on its own (every key is optional).
            key = normalized
                .iter()
                .find(|(k, v)| {
                    let alone = toml::Table::from_iter([((*k).clone(), (*v).clone())]);
                    T::deserialize(toml::Value::Table(alone)).is_err()
                })
                .map_or(key, |(k, _)| k.clone());
        }
        fail(reword(&key, &e.into_inner().to_string(), keys))
    })
}

/// The keys a `--config` file accepts, in the order `--help` lists the flags (serde's own list
/// in its "unknown field" message is empty since `RunArgs` flattens `GeometryArgs`).
fn run_keys() -> String {
    use clap::Args;
    RunArgs::augment_args(clap::Command::new("run"))
        .get_arguments()
        .filter_map(|a| a.get_long())
        .filter(|long| *long != "config")
        .collect::<Vec<_>>()
        .join(", ")
}

/// serde's wording made into "key, what was wrong, what is accepted".
fn reword(key: &str, message: &str, keys: &str) -> String {
    let message = one_line(message)
        .replace("expected u16", "expected a port number from 0 to 65535")
        .replace(
            "expected u64",
            "expected a whole number from 0 to 18446744073709551615",
        );
    if key == "bind" {
        return format!(
            "key `bind`: {message}; accepted: an IP address such as 127.0.0.1, 192.168.1.20 or 0.0.0.0"
        );
    }
    if let Some(rest) = message.strip_prefix("unknown field `") {
        let name = rest.split_once('`').map_or(rest, |(name, _)| name);
        return format!("unknown key `{name}`; accepted keys: {keys}");
    }
    // "invalid type: string \"two\", expected a finite decimal number", or "invalid value: …"
    let got_accepted = ["invalid type: ", "invalid value: "]
        .iter()
        .find_map(|prefix| message.strip_prefix(prefix))
        .and_then(|rest| rest.rsplit_once(", expected "));
    match got_accepted {
        Some((got, accepted)) => {
            format!("key `{key}`: {got} is not accepted; accepted: {accepted}")
        }
        None => format!("key `{key}`: {message}"),
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use crate::config::RunSettings;
    use crate::config::flags::RunArgs;
    use std::io::Write;

    fn resolve(text: &str) -> anyhow::Result<RunSettings> {
        let mut f = tempfile::Builder::new().suffix(".toml").tempfile().unwrap();
        f.write_all(text.as_bytes()).unwrap();
        RunSettings::resolve(&RunArgs {
            config: Some(f.path().to_path_buf()),
            ..Default::default()
        })
    }

    #[test]
    fn bad_files_name_the_key_and_what_is_accepted() {
        for (text, key, accepted) in [
            ("rot-deg = nan\n", "`rot-deg`", "a finite decimal number"),
            ("duration = -3\n", "`duration`", "seconds > 0"),
            (
                "integrator = \"rk4\"\n",
                "`integrator`",
                "euler, rk2, exact",
            ),
            ("integrator = 1e-300\n", "`integrator`", "euler, rk2, exact"),
            ("tx = \"two\"\n", "`tx`", "a finite decimal number"),
            ("speed = 1e-300\n", "`speed`", "0.001 to 10000"),
            ("speed = 5e-324\n", "`speed`", "0.001 to 10000"),
            ("seed = -1\n", "`seed`", "a whole number"),
            ("seed = 1.5\n", "`seed`", "a whole number"),
            ("sim = 3\n", "`sim`", "builtin, coppelia"),
            (
                "sim-url = \"localhost:1\"\n",
                "`sim-url`",
                "tcp://HOST:PORT",
            ),
            ("sim-timeout = 1e9\n", "`sim-timeout`", "at most 86400"),
            ("web-port = 70000\n", "`web-port`", "a port number"),
            ("spawn = \"yes\"\n", "`spawn`", "a boolean"),
            ("scene = 5\n", "`scene`", "a string"),
            ("bind = \"everywhere\"\n", "`bind`", "IP address"),
            // Keys of the flattened geometry settings: serde loses their path.
            ("half-track = -1\n", "`half-track`", "metres > 0"),
            ("tx = 1\nnoise_k = 2\n", "`noise-k`", "from 0 to 1"),
            (
                "speling = 1\n",
                "`speling`",
                "accepted keys: scene, duration",
            ),
        ] {
            let err = resolve(text).expect_err(text);
            let msg = format!("{err:#}");
            assert!(
                msg.contains(key) && msg.contains(accepted) && !msg.contains('\n'),
                "{text:?} → {msg}"
            );
            for jargon in ["invalid type", "invalid value", "variant", "unknown field"] {
                assert!(!msg.contains(jargon), "{text:?} → {msg}");
            }
            assert_eq!(crate::error::exit_code_of(&err), 2);
        }
        let err = resolve("tx = = 1\n").unwrap_err();
        assert!(format!("{err:#}").starts_with("config "), "{err:#}");
    }

    #[test]
    fn file_keys_are_the_flags_keys_with_either_spelling() {
        let err = resolve("rot_deg = 30\nrot-deg = 45\n").unwrap_err();
        assert!(
            format!("{err:#}").contains("`rot-deg` is given twice"),
            "{err:#}"
        );
        let s = resolve("rot_deg = 30\n").unwrap();
        assert_eq!(s.experiment.rot_deg, 30.0);
        let s = resolve("grpc_port = 9999\nno_linger = true\nfile-chunk-steps = 7\n").unwrap();
        assert_eq!(s.outputs.grpc_port, 9999);
        assert!(!s.linger);
        assert_eq!(s.outputs.file_chunk_steps, 7);
        // The output keys (one group of flags, `OutputArgs`, holding `RerunArgs`) are as flat
        // in the file as on the command line.
        let s = resolve(
            "save = \"lesson.rrd\"\nweb = true\nbind = \"0.0.0.0\"\n\
             web_history = \"1MB\"\ntab = 3\n",
        )
        .unwrap();
        assert_eq!(s.outputs.save, Some(std::path::PathBuf::from("lesson.rrd")));
        assert!(s.outputs.web);
        assert_eq!(s.outputs.bind.to_string(), "0.0.0.0");
        assert_eq!(s.outputs.web_history.as_bytes(), 1_000_000);
        assert_eq!(s.outputs.tab, 2);
    }
}
