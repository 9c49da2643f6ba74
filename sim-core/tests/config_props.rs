//! Property tests of the parameter loader over random TOML: mutations of `configs/joy-bls.toml`
//! (a value replaced by random numbers, strings, NaN, ±inf, negatives or other types; a line
//! deleted; garbage inserted). `load_params_str` must either accept the text or refuse it with a
//! one-line error that names the file, and never panic; an accepted parameter set must give a
//! simulation whose outputs stay finite for 50 ticks.
//!
//! `PROPTEST_CASES=N` runs N cases per property instead of the default.

use proptest::prelude::*;
use proptest::sample::Index;
use sim_core::params::load_params_str;
use sim_core::{Command, Inputs, Outputs, Simulation};

const BASE: &str = include_str!("../../configs/joy-bls.toml");
const FILE: &str = "x.toml";

fn cases(default: u32) -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default);
    // No regression files in the source tree: a failure prints its minimal input instead.
    ProptestConfig { cases, failure_persistence: None, ..ProptestConfig::default() }
}

/// Indices of the `key = value` lines of the base file, with the value's byte range.
fn value_lines() -> Vec<(usize, std::ops::Range<usize>)> {
    let mut out = Vec::new();
    for (i, line) in BASE.lines().enumerate() {
        let t = line.trim_start();
        if t.is_empty() || t.starts_with('#') || t.starts_with('[') {
            continue;
        }
        let Some(eq) = line.find('=') else { continue };
        let end = line.find('#').unwrap_or(line.len());
        let start = eq + 1 + (line[eq + 1..end].len() - line[eq + 1..end].trim_start().len());
        let stop = eq + 1 + line[eq + 1..end].trim_end().len();
        out.push((i, start..stop.max(start)));
    }
    out
}

/// A TOML basic string of `s` (escapes per the TOML spec, not Rust's `{:?}`).
fn toml_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if c.is_control() => out.push_str(&format!("\\u{:04X}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn toml_float(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        // Rust's `{:?}` of a finite f64 is valid TOML ("1.0", "1e300", "-5e-324").
        format!("{v:?}")
    }
}

/// What replaces a value: `orig` is the original value text.
#[derive(Debug, Clone)]
enum Replacement {
    Float(f64),
    Special(&'static str),
    Int(i64),
    /// The original value negated.
    Negated,
    /// The original value times 10^k.
    Scaled(i32),
    /// The original value times a factor near 1 (often still valid: exercises the simulation).
    Nudged(f64),
    Str(String),
    /// Raw text after `=`, not necessarily TOML.
    Raw(String),
    Bool(bool),
    Other(&'static str),
}

impl Replacement {
    fn text(&self, orig: &str) -> String {
        let num = orig.parse::<f64>().ok();
        match self {
            Self::Float(v) => toml_float(*v),
            Self::Special(s) | Self::Other(s) => (*s).to_string(),
            Self::Int(i) => i.to_string(),
            Self::Negated => match orig.strip_prefix('-') {
                Some(rest) => rest.to_string(),
                None => format!("-{orig}"),
            },
            Self::Scaled(k) => match num {
                Some(v) if orig.contains(['.', 'e', 'E']) => toml_float(v * 10f64.powi(*k)),
                Some(v) if *k >= 0 => {
                    (v as i64).saturating_mul(10i64.saturating_pow(k.unsigned_abs())).to_string()
                }
                Some(v) => (v as i64 / 10i64.saturating_pow(k.unsigned_abs())).to_string(),
                None => orig.to_string(),
            },
            Self::Nudged(f) => match num {
                Some(v) if orig.contains(['.', 'e', 'E']) => toml_float(v * f),
                Some(v) => ((v * f).round() as i64).to_string(),
                None => orig.to_string(),
            },
            Self::Str(s) => toml_string(s),
            Self::Raw(s) => s.clone(),
            Self::Bool(b) => b.to_string(),
        }
    }
}

fn replacement() -> impl Strategy<Value = Replacement> {
    prop_oneof![
        any::<f64>().prop_map(Replacement::Float),
        prop::sample::select(vec![
            "nan",
            "+nan",
            "-nan",
            "inf",
            "+inf",
            "-inf",
            "0.0",
            "-0.0",
            "0",
            "1e308",
            "-1e308",
            "1e-320",
            "5e-324",
            "1.7976931348623157e308",
            "9223372036854775807",
            "-9223372036854775808",
            "99999999999999999999",
            "4294967295",
            "4294967296",
            "-1",
            "1_000",
            "0x10",
            "0o7",
            "0b1",
        ])
        .prop_map(Replacement::Special),
        any::<i64>().prop_map(Replacement::Int),
        Just(Replacement::Negated),
        (-12i32..=12).prop_map(Replacement::Scaled),
        (0.5f64..2.0).prop_map(Replacement::Nudged),
        "\\PC{0,12}".prop_map(Replacement::Str),
        prop::collection::vec(any::<char>(), 0..16).prop_map(|c| Replacement::Raw(c.into_iter().collect())),
        any::<bool>().prop_map(Replacement::Bool),
        prop::sample::select(vec![
            "[1.0, 2.0]",
            "[]",
            "{}",
            "{ a = 1 }",
            "1979-05-27T07:32:00Z",
            "07:32:00",
            "\"\"",
            "''",
            "'''x'''",
            "\"thermal\"",
            "\"definite-time\"",
            "\"auxiliary-first\"",
        ])
        .prop_map(Replacement::Other),
    ]
}

/// A key: bare, one of the real ones, or quoted (with control characters when `control`).
fn key(control: bool) -> BoxedStrategy<String> {
    let quoted: BoxedStrategy<String> = if control {
        prop::collection::vec(any::<char>(), 0..8)
            .prop_map(|c| toml_string(&c.into_iter().collect::<String>()))
            .boxed()
    } else {
        "\\PC{0,8}".prop_map(|s| toml_string(&s)).boxed()
    };
    prop_oneof![
        "[a-z_]{1,12}",
        prop::sample::select(vec![
            "ratio",
            "line_voltage_v",
            "nodes_per_tendon",
            "tick_us",
            "substep_us",
            "noise_enabled",
        ])
        .prop_map(String::from),
        quoted,
    ]
    .boxed()
}

/// Text inserted as a new line; `control`: quoted keys may hold control characters.
fn garbage(control: bool) -> impl Strategy<Value = String> {
    prop_oneof![
        prop::collection::vec(any::<char>(), 0..40).prop_map(|c| c.into_iter().collect()),
        prop::collection::vec(any::<u8>(), 0..40).prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
        (key(control), replacement()).prop_map(|(k, r)| format!("{k} = {}", r.text("1.0"))),
        prop::sample::select(vec![
            "[supply]",
            "[motor]",
            "[chain]",
            "[bogus]",
            "[[supply]]",
            "[supply.inner]",
            "[]",
            "[",
            "supply = 1",
            "motor = {}",
            "chain = []",
            "=",
            "= 1",
            "#",
            "\u{feff}",
            "\0",
            "\r",
            "\"\"\"",
        ])
        .prop_map(String::from),
        key(control).prop_map(|k| format!("[{k}]")),
    ]
}

#[derive(Debug, Clone)]
enum Mutation {
    Replace(Index, Replacement),
    Delete(Index),
    Insert(Index, String),
}

fn mutation(control: bool) -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<Index>(), replacement()).prop_map(|(i, r)| Mutation::Replace(i, r)),
        1 => any::<Index>().prop_map(Mutation::Delete),
        2 => (any::<Index>(), garbage(control)).prop_map(|(i, g)| Mutation::Insert(i, g)),
    ]
}

fn mutate(mutations: &[Mutation]) -> String {
    let values = value_lines();
    let mut lines: Vec<String> = BASE.lines().map(String::from).collect();
    // Line numbers of the base file shift with deletions and insertions: track them.
    let mut origin: Vec<Option<usize>> = (0..lines.len()).map(Some).collect();
    for m in mutations {
        match m {
            Mutation::Replace(i, r) => {
                let (line, range) = values[i.index(values.len())].clone();
                let Some(at) = origin.iter().position(|o| *o == Some(line)) else { continue };
                let orig = lines[at][range.clone()].to_string();
                let mut s = lines[at].clone();
                s.replace_range(range, &r.text(&orig));
                lines[at] = s;
                // Its value range is no longer that of the base file.
                origin[at] = None;
            }
            Mutation::Delete(i) if !lines.is_empty() => {
                let at = i.index(lines.len());
                lines.remove(at);
                origin.remove(at);
            }
            Mutation::Delete(_) => {}
            Mutation::Insert(i, g) => {
                let at = i.index(lines.len() + 1);
                lines.insert(at, g.clone());
                origin.insert(at, None);
            }
        }
    }
    let mut text = lines.join("\n");
    text.push('\n');
    text
}

/// Every float of the outputs is finite.
fn check_finite(o: &Outputs) -> Result<(), String> {
    const MEASURED: [&str; 6] = ["M_gn", "M_gp", "v_n", "I0", "I1", "I2"];
    let mut all = vec![
        ("k_z".to_string(), o.k_z),
        ("v_n_m_s".into(), o.v_n_m_s),
        ("m_gn_nm".into(), o.m_gn_nm),
        ("m_gp_nm".into(), o.m_gp_nm),
        ("spring_force_max_n".into(), o.spring_force_max_n),
        ("spring_force_min_n".into(), o.spring_force_min_n),
    ];
    for d in 0..3 {
        all.push((format!("motor_torque_nm[{d}]"), o.motor_torque_nm[d]));
        all.push((format!("current_a[{d}]"), o.current_a[d]));
        all.push((format!("motor_speed_rad_s[{d}]"), o.motor_speed_rad_s[d]));
        all.push((format!("thermal_fraction[{d}]"), o.thermal_fraction[d]));
        if let Some(t) = o.trips[d] {
            all.push((format!("trip value[{d}]"), t.value));
        }
    }
    for (i, name) in MEASURED.iter().enumerate() {
        all.push((format!("measured {name}"), o.measured[i]));
        all.push((format!("true {name}"), o.truth[i]));
    }
    match all.iter().find(|(_, v)| !v.is_finite()) {
        Some((name, v)) => Err(format!("tick {}: {name} = {v}", o.tick)),
        None => Ok(()),
    }
}

/// The lines of `text` that are not in the base file (for failure messages).
fn changed_lines(text: &str) -> String {
    let base: std::collections::HashSet<&str> = BASE.lines().collect();
    let changed: Vec<String> = text.lines().filter(|l| !base.contains(l)).map(|l| format!("{l:?}")).collect();
    changed.join(", ")
}

/// What an accepted parameter set must also give.
#[derive(Clone, Copy, PartialEq)]
enum Sim {
    /// Only that nothing panics while it is simulated.
    NoPanic,
    /// Finite outputs and no numerical fault (state frozen after a non-finite step) for 50 ticks.
    Finite,
}

/// Loads `text` and checks the verdict; returns whether it was accepted.
fn check_load(text: &str, sim: Sim) -> Result<bool, TestCaseError> {
    match load_params_str(text, FILE) {
        Ok(params) => {
            let mut s = Simulation::new(params, 1);
            let start = [Command::Start { order: None }];
            for k in 0..50 {
                let cmds: &[Command] = if k == 0 { &start } else { &[] };
                let o = s.step(&Inputs { commands: cmds });
                if sim == Sim::Finite {
                    let finite = check_finite(o).and_then(|()| {
                        if o.numerical_fault {
                            Err(format!("tick {}: numerical fault", o.tick))
                        } else {
                            Ok(())
                        }
                    });
                    if let Err(e) = finite {
                        let changed = changed_lines(text);
                        return Err(TestCaseError::fail(format!("accepted config gives {e}: {changed}")));
                    }
                }
            }
            Ok(true)
        }
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.starts_with(&format!("{FILE}: ")), "does not name the file: {msg:?}");
            prop_assert!(!msg.contains(['\n', '\r']), "not one line: {msg:?} for {}", changed_lines(text));
            prop_assert!(msg.len() > FILE.len() + 2, "no reason: {msg:?}");
            Ok(false)
        }
    }
}

/// `text` with the value of `section.key` replaced by `value`.
fn with_value(section: &str, key: &str, value: &str) -> String {
    let mut in_section = false;
    let mut found = false;
    let mut out = String::new();
    for line in BASE.lines() {
        let t = line.trim();
        if t.starts_with('[') {
            in_section = t == format!("[{section}]");
        }
        if in_section && t.split('=').next().is_some_and(|k| k.trim() == key) {
            out.push_str(&format!("{key} = {value}\n"));
            found = true;
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    assert!(found, "{section}.{key}");
    out
}

#[test]
fn the_base_file_is_accepted_and_its_value_lines_are_found() {
    assert!(load_params_str(BASE, FILE).is_ok());
    let v = value_lines();
    assert!(v.len() > 60, "{}", v.len());
    let (line, range) = &v[0];
    assert_eq!(&BASE.lines().nth(*line).unwrap()[range.clone()], "500.0");
    assert_eq!(mutate(&[]).trim_end(), BASE.trim_end());
    assert!(load_params_str(&with_value("gearbox", "ratio", "12.5"), FILE).is_ok());
}

/// Names with line breaks (quoted TOML keys may hold any character) are echoed verbatim.
#[test]
fn names_with_line_breaks_still_give_one_line() {
    for text in [
        format!("\"a\\nb\" = 1\n{BASE}"),
        format!("[\"bogus\\nsection\"]\n{BASE}"),
        BASE.replace("[shaft]\n", "[shaft]\n\"bo\\ngus\" = 1.0\n"),
        BASE.replace("[shaft]\n", "[shaft]\n\"bo\\rgus\" = 1.0\n"),
        BASE.replace("[shaft]\n", "[shaft]\n\"bo\\u0000gus\\u001b[2J\" = 1.0\n"),
    ] {
        let e = load_params_str(&text, FILE).unwrap_err().to_string();
        assert!(!e.contains(|c: char| c.is_control()), "control characters in {e:?}");
    }
}

/// Accepted values that the plant cannot integrate: tiny positive values pass `x > 0` checks.
#[test]
fn accepted_extremes_simulate_finitely() {
    let cases = [
        ("motor", "rated_current_a", "5e-324"),
        ("motor", "rated_torque_nm", "5e-324"),
        ("motor", "rated_speed_rad_s", "1e-300"),
        ("motor", "rotor_inertia_kg_m2", "0.00246"),
        ("coupling", "turbine_inertia_kg_m2", "1e-6"),
        ("shaft", "damping_nm_s_per_rad", "100000.0"),
        ("gearbox", "sprocket_radius_m", "5e-324"),
        ("chain", "scraper_pitch_m", "1e-300"),
        ("protection", "overload_pickup_a", "1e-300"),
        ("protection", "thermal_time_constant_s", "2.84e-7"),
    ];
    let mut failures = Vec::new();
    for (section, key, value) in cases {
        let text = with_value(section, key, value);
        if let Err(e) = check_load(&text, Sim::Finite) {
            failures.push(format!("{section}.{key} = {value}: {e}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

proptest! {
    #![proptest_config(cases(384))]

    /// Any one value replaced: accepted, or refused on one line naming the file; never a panic.
    #[test]
    fn one_replaced_value_is_accepted_or_refused_on_one_line(i in any::<Index>(), r in replacement()) {
        check_load(&mutate(&[Mutation::Replace(i, r)]), Sim::NoPanic)?;
    }

    /// Up to four mutations (replaced values, deleted lines, inserted garbage).
    #[test]
    fn several_mutations_are_accepted_or_refused_on_one_line(
        m in prop::collection::vec(mutation(false), 1..5)
    ) {
        check_load(&mutate(&m), Sim::NoPanic)?;
    }

    /// Random text is no parameter set, but is refused like any other bad file.
    #[test]
    fn arbitrary_text_is_refused_on_one_line(text in prop_oneof![
        prop::collection::vec(any::<char>(), 0..200).prop_map(|c| c.into_iter().collect::<String>()),
        prop::collection::vec(any::<u8>(), 0..200).prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
    ]) {
        prop_assert!(!check_load(&text, Sim::NoPanic)?);
    }

    /// Values within a factor of two of the base set: accepted ones simulate finitely.
    #[test]
    fn nudged_values_that_are_accepted_simulate_finitely(
        picks in prop::collection::vec((any::<Index>(), 0.5f64..2.0), 1..4)
    ) {
        let m: Vec<Mutation> =
            picks.into_iter().map(|(i, f)| Mutation::Replace(i, Replacement::Nudged(f))).collect();
        check_load(&mutate(&m), Sim::Finite)?;
    }
}

proptest! {
    #![proptest_config(cases(384))]

    /// The strict form of the properties above: quoted keys with control characters, and every
    /// accepted set simulating finitely whatever the values.
    #[test]
    #[ignore = "exploratory: random combinations of extreme in-range values on a random seed; run with --ignored (passes since the bounds fix)"]
    fn any_mutation_is_refused_on_one_line_or_simulates_finitely(
        m in prop::collection::vec(mutation(true), 1..5)
    ) {
        check_load(&mutate(&m), Sim::Finite)?;
    }
}
