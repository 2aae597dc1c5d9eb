//! Reading a scene: TOML text or a file (built-in names first), `--set KEY=VALUE` overrides on
//! the TOML tree, and errors that name the file, line and column or the key.

use super::*;
use crate::models::from_word;

impl Scene {
    /// Parse a scene from TOML text, applying `--set KEY=VALUE` overrides, and validate it.
    pub fn parse(text: &str, overrides: &[String]) -> Result<Scene, SphError> {
        Scene::parse_from(text, "scene file", overrides)
    }

    /// [`parse`](Self::parse) with the name of the text's source (a file path), which a TOML
    /// syntax error names with the line and column: `scenes/x.toml:3:7: TOML syntax error: …`.
    pub fn parse_from(text: &str, source: &str, overrides: &[String]) -> Result<Scene, SphError> {
        Scene::parse_from_dir(text, source, overrides, None)
    }

    /// [`parse_from`](Self::parse_from) with the directory relative mesh files are read from
    /// (the scene file's), which [`Scene::base_dir`] keeps.
    pub fn parse_from_dir(
        text: &str,
        source: &str,
        overrides: &[String],
        base_dir: Option<&std::path::Path>,
    ) -> Result<Scene, SphError> {
        let mut value: toml::Value = toml::from_str(text).map_err(|e| {
            let at = e
                .span()
                .map(|s| line_column(text, s.start))
                .map_or(String::new(), |(l, c)| format!(":{l}:{c}"));
            // toml's message has a line per expectation: keep it on one line
            let msg = e.message().trim_end().replace('\n', "; ");
            SphError::Other(format!("{source}{at}: TOML syntax error: {msg}"))
        })?;
        let mut set_keys = Vec::new();
        for o in overrides {
            set_keys.push(apply_override(&mut value, o)?);
        }
        let per_scheme = apply_per_scheme(&mut value, &set_keys)?;
        let mut scene = deserialize(value)?;
        scene.per_scheme = per_scheme;
        if let Some(re) = scene.initial.as_ref().and_then(|i| i.reynolds) {
            if !(re > 0.0 && re.is_finite()) {
                return Err(bad(
                    "initial.reynolds",
                    format!("must be positive, got {re}"),
                ));
            }
            if scene.physics.viscosity != ViscosityName::Laminar {
                return Err(bad(
                    "initial.reynolds",
                    "sets the laminar viscosity ν = U L / Re: needs physics.viscosity = \"laminar\"",
                ));
            }
            let Some((lo, hi)) = scene.bounds() else {
                return Err(bad(
                    "initial.reynolds",
                    "needs a [domain] for the length scale L",
                ));
            };
            let u0 = scene.initial.as_ref().map_or(1.0, |i| i.u0);
            scene.physics.nu = u0 * (hi[0] - lo[0]) / re;
        }
        scene.base_dir = base_dir.map(|d| d.to_path_buf());
        scene.validate()?;
        Ok(scene)
    }

    /// Load a scene by built-in name or file path.
    pub fn load(name_or_path: &str, overrides: &[String]) -> Result<Scene, SphError> {
        if let Some((name, text)) = BUILTIN_SCENES.iter().find(|(n, _)| *n == name_or_path) {
            return Scene::parse_from(text, &format!("built-in scene {name}"), overrides);
        }
        let text = std::fs::read_to_string(name_or_path).map_err(|e| {
            SphError::Other(format!(
                "cannot read scene `{name_or_path}` ({e}); built-in scenes: {}",
                BUILTIN_SCENES
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
        Scene::parse_from_dir(
            &text,
            name_or_path,
            overrides,
            std::path::Path::new(name_or_path).parent(),
        )
    }
}

/// 1-based line and column (in characters) of byte offset `at` of `text`.
pub(super) fn line_column(text: &str, at: usize) -> (usize, usize) {
    let before = &text[..text.floor_char_boundary(at.min(text.len()))];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// The scene from its TOML tree, an error naming the key that does not fit.
fn deserialize(value: toml::Value) -> Result<Scene, SphError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if path.is_empty() || path == "." {
            SphError::Other(format!("scene: {}", inner.message()))
        } else {
            SphError::invalid(path, inner.message().to_string())
        }
    })
}

/// The table of a scene's settings per scheme: `[per_scheme.<scheme word>]` holds scene keys
/// (nested tables, as at the top level) that apply when `scheme` is that word, over the
/// scene's own values. A key given with `--set` wins over both. Every scheme's table must name
/// a scheme and give a scene that reads (a typo in a table that the run does not use is an
/// error too); the table itself is not part of the [`Scene`].
const PER_SCHEME: &str = "per_scheme";

/// Merge the `[per_scheme.<scheme>]` table of the scene's scheme into `root` and remove the
/// `per_scheme` table; `set_keys` are the dotted keys given with `--set`, which it leaves alone.
/// Returns the schemes that have a table.
fn apply_per_scheme(
    root: &mut toml::Value,
    set_keys: &[String],
) -> Result<Vec<SchemeName>, SphError> {
    let Some(table) = root.as_table_mut() else {
        return Ok(Vec::new());
    };
    let Some(per) = table.remove(PER_SCHEME) else {
        return Ok(Vec::new());
    };
    let per = match per {
        toml::Value::Table(t) => t,
        _ => return Err(bad(PER_SCHEME, "must be a table of scheme words")),
    };
    let scheme = table
        .get("scheme")
        .and_then(|s| s.as_str())
        .map(str::to_string);
    let mut chosen = None;
    let mut schemes = Vec::new();
    for (word, settings) in &per {
        let key = format!("{PER_SCHEME}.{word}");
        schemes.push(from_word::<SchemeName>(&key, word)?);
        if !settings.is_table() {
            return Err(bad(&key, "must be a table of scene keys"));
        }
        let mut merged = root.clone();
        merge_settings(&mut merged, settings, "", set_keys);
        if let Err(e) = deserialize(merged) {
            // a bad key of the scene itself (or of a --set) is reported as such, not as the
            // table's
            deserialize(root.clone())?;
            return Err(SphError::Other(format!("{key}: {e}")));
        }
        if scheme.as_deref() == Some(word.as_str()) {
            chosen = Some(settings);
        }
    }
    if let Some(settings) = chosen {
        merge_settings(root, settings, "", set_keys);
    }
    Ok(schemes)
}

/// Copy the leaves of `settings` into `root` at the same paths, except the dotted keys of
/// `set_keys` (and whatever lies below them).
fn merge_settings(
    root: &mut toml::Value,
    settings: &toml::Value,
    prefix: &str,
    set_keys: &[String],
) {
    let (Some(dst), Some(src)) = (root.as_table_mut(), settings.as_table()) else {
        return;
    };
    for (k, v) in src {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        if set_keys.contains(&path) {
            continue;
        }
        match (dst.get_mut(k), v) {
            (Some(d @ toml::Value::Table(_)), toml::Value::Table(_)) => {
                merge_settings(d, v, &path, set_keys)
            }
            _ => {
                dst.insert(k.clone(), v.clone());
            }
        }
    }
}

/// Apply one `KEY=VALUE` override (dotted path for nested keys) to the TOML tree; returns the
/// key.
fn apply_override(root: &mut toml::Value, spec: &str) -> Result<String, SphError> {
    let (key, raw) = spec
        .split_once('=')
        .ok_or_else(|| bad("--set", format!("`{spec}` is not KEY=VALUE")))?;
    let key = key.trim();
    if key.is_empty() {
        return Err(bad("--set", format!("`{spec}` names no key")));
    }
    // TOML literal if it parses as one (numbers, booleans, arrays), else a plain string.
    let value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.trim().to_string()));
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = root;
    for (n, part) in parts.iter().enumerate() {
        let table = cur
            .as_table_mut()
            .ok_or_else(|| bad(key, format!("`{}` is not a table", parts[..n].join("."))))?;
        // `obstacle[0]`: entry 0 of the array of tables `[[obstacle]]`, which must exist
        let (name, index) = match part.strip_suffix(']').and_then(|p| p.split_once('[')) {
            Some((name, i)) => {
                let i: usize = i.parse().map_err(|_| {
                    bad(
                        key,
                        format!("`[{i}]` in `{part}` is not an index (0, 1, ...)"),
                    )
                })?;
                (name, Some(i))
            }
            None => (*part, None),
        };
        let last = n + 1 == parts.len();
        let Some(i) = index else {
            if last {
                table.insert(name.to_string(), value);
                return Ok(key.to_string());
            }
            cur = table
                .entry(name.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            continue;
        };
        let entries = match table.get_mut(name).and_then(|v| v.as_array_mut()) {
            Some(entries) if i < entries.len() => entries,
            other => {
                return Err(bad(
                    key,
                    format!(
                        "the scene has {} `{name}` entries, so `{name}[{i}]` does not exist",
                        other.map_or(0, |a| a.len())
                    ),
                ))
            }
        };
        if last {
            entries[i] = value;
            return Ok(key.to_string());
        }
        cur = &mut entries[i];
    }
    Ok(key.to_string())
}
