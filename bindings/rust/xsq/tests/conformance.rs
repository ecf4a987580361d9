//! The Rust driver of the conformance suite (tests/conformance/README.md): runs every scenario of
//! tests/conformance/scenarios.txt (or $XSQ_CONFORMANCE) through the safe layer and compares
//! each result with the expected one. Run by ctest as conformance.rust.

use std::path::PathBuf;

use xsq::{Agent, Config, Env, Status};

const STATUS_NAMES: [&str; 25] = [
    "OK",
    "NULL_ARGUMENT",
    "INVALID_ARGUMENT",
    "OUT_OF_RANGE",
    "UNKNOWN_KEY",
    "WRONG_TYPE",
    "PARSE",
    "IO",
    "BUFFER_TOO_SMALL",
    "CALLBACK",
    "NUMERIC",
    "UNKNOWN_NAME",
    "OUT_OF_MEMORY",
    "INTERNAL",
    "PLUGIN_NOT_LOADABLE",
    "PLUGIN_NO_ENTRY",
    "PLUGIN_ABI_MISMATCH",
    "PLUGIN_STRUCT_SIZE",
    "PLUGIN_MISSING_FUNCTION",
    "PLUGIN_INVALID_NAME",
    "PLUGIN_DUPLICATE",
    "PLUGIN_CREATE",
    "PLUGIN_CONTRACT",
    "STATE",
    "CANCELLED",
];

/// A command's failure: a libxsq status, or a mistake of the description itself.
enum Failure {
    Status(Status),
    Bad(String),
}

impl From<xsq::Error> for Failure {
    fn from(e: xsq::Error) -> Failure {
        Failure::Status(e.status)
    }
}

type Outcome = Result<Vec<String>, Failure>;

fn is_integer(v: &str) -> bool {
    let digits = v.strip_prefix('-').or_else(|| v.strip_prefix('+')).unwrap_or(v);
    !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit())
}

/// KEY=VALUE tokens, typed by spelling: true/false a bool, an integer an i64 (above the i64
/// range: its two's-complement bits), another number an f64, anything else a string.
fn config(tokens: &[&str]) -> Result<Config, Failure> {
    let mut c = Config::new()?;
    for t in tokens {
        let (k, v) =
            t.split_once('=').ok_or_else(|| Failure::Bad(format!("not KEY=VALUE: {}", t)))?;
        if v == "true" || v == "false" {
            c.set(k, v == "true")?;
        } else if is_integer(v) {
            let i = if v.starts_with('-') {
                v.parse::<i64>()
            } else {
                v.parse::<u64>().map(|u| u as i64)
            };
            c.set(k, i.map_err(|e| Failure::Bad(e.to_string()))?)?;
        } else if let Ok(f) = v.parse::<f64>() {
            c.set(k, f)?;
        } else {
            c.set(k, v)?;
        }
    }
    Ok(c)
}

fn int<T: std::str::FromStr>(t: &str) -> Result<T, Failure> {
    t.parse::<T>().map_err(|_| Failure::Bad(format!("not a number: {}", t)))
}

fn flag(b: bool) -> String {
    (if b { "1" } else { "0" }).to_string()
}

/// README.md's corridor: a draw that is a multiple of 5 leaves the state as it is.
struct Corridor {
    n: i32,
}

impl xsq::Model for Corridor {
    fn reset(&mut self, _random: u64) -> Result<i32, String> {
        Ok(0)
    }
    fn step(&mut self, s: i32, a: i32, random: u64) -> Result<(i32, f64, bool), String> {
        let t = if random % 5 == 0 {
            s
        } else if a == 1 {
            s + 1
        } else {
            (s - 1).max(0)
        };
        Ok((t, if t == self.n - 1 { 10.0 } else { -1.0 }, t == self.n - 1))
    }
}

#[derive(Default)]
struct World {
    env: Option<Env>,
    agent: Option<Agent>,
    state: i32,
    ckpt: PathBuf,
    base: PathBuf, // the description's folder, for relative paths
}

impl World {
    fn env(&mut self) -> Result<&mut Env, Failure> {
        self.env.as_mut().ok_or_else(|| Failure::Bad("no environment".into()))
    }
    fn agent(&mut self) -> Result<&mut Agent, Failure> {
        self.agent.as_mut().ok_or_else(|| Failure::Bad("no agent".into()))
    }

    fn step(&mut self, a: i32) -> Result<xsq::Step, Failure> {
        let st = self.env()?.step(a)?;
        self.state = st.state;
        Ok(st)
    }

    fn run(&mut self, c: &str, t: &[&str]) -> Outcome {
        match c {
            "env" | "corridor" => {
                self.agent = None;
                self.env = None;
                self.env = Some(if c == "corridor" {
                    let n: i32 = int(t[0])?;
                    let xs: Vec<f64> = (0..n).map(f64::from).collect();
                    Env::from_model(n, 2, &xs, &[-1.0, 1.0], int(t[1])?, Corridor { n })?
                } else {
                    Env::create(t[0], Some(&config(&t[1..])?))?
                });
                Ok(vec![])
            }
            "reset" => {
                if let Some(seed) = t.first() {
                    let seed = int::<u64>(seed)?;
                    self.env()?.seed(seed)?;
                }
                self.state = self.env()?.reset()?;
                Ok(vec![self.state.to_string()])
            }
            "step" => {
                let st = self.step(int(t[0])?)?;
                Ok(vec![
                    st.state.to_string(),
                    st.reward.to_string(),
                    flag(st.terminated),
                    flag(st.truncated),
                ])
            }
            "walk" | "episode" => {
                let (mut ret, mut n, mut term, mut trunc) = (0.0, 0, false, false);
                while !term && !trunc {
                    let a = if c == "walk" {
                        int(t[0])?
                    } else {
                        let s = self.state;
                        self.agent()?.act(s)?
                    };
                    let st = self.step(a)?;
                    ret += st.reward;
                    n += 1;
                    term = st.terminated;
                    trunc = st.truncated;
                }
                Ok(vec![
                    n.to_string(),
                    self.state.to_string(),
                    ret.to_string(),
                    flag(term),
                    flag(trunc),
                ])
            }
            "agent" => {
                self.agent = None;
                let cfg = config(&t[1..])?;
                let agent = Agent::new(t[0], self.env()?, Some(&cfg))?;
                self.agent = Some(agent);
                Ok(vec![])
            }
            "agent_seed" => {
                let seed = int::<u64>(t[0])?;
                self.agent()?.seed(seed)?;
                Ok(vec![])
            }
            "act" => {
                let (s, n) = (int::<i32>(t[0])?, int::<usize>(t[1])?);
                let agent = self.agent()?;
                let mut out = vec![];
                for _ in 0..n {
                    out.push(agent.act(s)?.to_string());
                }
                Ok(out)
            }
            "update" | "update_next" => {
                let (s, a, r, s2) = (int(t[0])?, int(t[1])?, int::<f64>(t[2])?, int(t[3])?);
                let term = t[4] != "0";
                if c == "update" {
                    self.agent()?.update(s, a, r, s2, term)?;
                } else {
                    let next: i32 = int(t[5])?;
                    let next = if next == -1 { None } else { Some(next) };
                    self.agent()?.update_next(s, a, r, s2, term, next, t[6] != "0")?;
                }
                Ok(vec![])
            }
            "q" => {
                let (s, a) = (int(t[0])?, int(t[1])?);
                Ok(vec![self.agent()?.q_value(s, a)?.to_string()])
            }
            "qsum" => {
                let mut h: u64 = 0xcbf29ce484222325;
                for v in self.agent()?.q_table()? {
                    for b in v.to_le_bytes() {
                        h = (h ^ u64::from(b)).wrapping_mul(0x100000001b3);
                    }
                }
                Ok(vec![format!("{:016x}", h)])
            }
            "train" => {
                let cfg = config(t)?;
                let mut out = vec![];
                let mut env =
                    self.env.take().ok_or_else(|| Failure::Bad("no environment".into()))?;
                let result = self.agent()?.train_with(&mut env, Some(&cfg), |step, mean| {
                    out.push(format!("{}:{}", step, mean));
                    true // go on
                });
                self.env = Some(env);
                result?;
                Ok(out)
            }
            "save_load" | "load" => {
                let path = if c == "load" { self.base.join(t[0]) } else { self.ckpt.clone() };
                if c == "save_load" {
                    let saved = self.agent()?.save(&path);
                    if saved.is_err() {
                        let _ = std::fs::remove_file(&path);
                    }
                    saved?;
                }
                let back = Agent::load(&path, self.env()?);
                if c == "save_load" {
                    let _ = std::fs::remove_file(&path);
                }
                self.agent = Some(back?);
                Ok(vec![])
            }
            _ => Err(Failure::Bad(format!("unknown command {}", c))),
        }
    }
}

/// Token by token: the same text, or the same numbers (step:mean pairs part by part).
fn same(expected: &[&str], actual: &[String]) -> bool {
    expected.len() == actual.len()
        && expected.iter().zip(actual).all(|(e, a)| {
            if *e == a {
                return true;
            }
            let (ep, ap): (Vec<&str>, Vec<&str>) = (e.split(':').collect(), a.split(':').collect());
            ep.len() == ap.len()
                && ep.iter().zip(&ap).all(|(x, y)| match (x.parse::<f64>(), y.parse::<f64>()) {
                    (Ok(u), Ok(v)) => u == v,
                    _ => false,
                })
        })
}

#[test]
fn conformance_scenarios() {
    let path = std::env::var("XSQ_CONFORMANCE").map(PathBuf::from).unwrap_or_else(|_| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../tests/conformance/scenarios.txt")
    });
    if std::env::var_os("XSQ_CONFORMANCE").is_none() && !path.exists() {
        // A copy of bindings/rust outside the source tree: the scenarios are not beside it.
        eprintln!(
            "conformance_scenarios: skipped: {} does not exist (set XSQ_CONFORMANCE to the source \
             tree's tests/conformance/scenarios.txt)",
            path.display()
        );
        return;
    }
    let text =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {}", path.display(), e));
    let ckpt =
        std::env::temp_dir().join(format!("xsq_conformance_rust_{}.ckpt", std::process::id()));
    let base = path.parent().map(PathBuf::from).unwrap_or_default();
    let mut world = World { ckpt: ckpt.clone(), base: base.clone(), ..World::default() };
    let (mut scenario, mut scenarios, mut commands, mut failures) =
        (String::from("(none)"), 0, 0, vec![]);
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if let Some(name) = line.strip_prefix("scenario ") {
            world = World { ckpt: ckpt.clone(), base: base.clone(), ..World::default() };
            scenario = name.to_string();
            scenarios += 1;
            continue;
        }
        let (command, expected) =
            line.split_once("=>").unwrap_or_else(|| panic!("line {}: no '=>'", i + 1));
        let tokens: Vec<&str> = command.split_whitespace().collect();
        let result = match world.run(tokens[0], &tokens[1..]) {
            Ok(r) if r.is_empty() => vec!["ok".to_string()],
            Ok(r) => r,
            Err(Failure::Status(s)) => vec![format!("!{}", STATUS_NAMES[s.0 as usize])],
            Err(Failure::Bad(why)) => panic!("{}:{}: {}", path.display(), i + 1, why),
        };
        commands += 1;
        let expected: Vec<&str> = expected.split_whitespace().collect();
        if !same(&expected, &result) {
            failures.push(format!(
                "{}:{}: scenario {}: {}\n  expected: {}\n  got:      {}",
                path.display(),
                i + 1,
                scenario,
                command.trim(),
                expected.join(" "),
                result.join(" ")
            ));
        }
    }
    println!(
        "Rust driver: {} scenarios, {} commands, {} mismatches",
        scenarios,
        commands,
        failures.len()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
