//! The safe layer: ownership, errors (status and message), buffers, callbacks and threads.
//! The shipped plugins are read from XSQ_PLUGIN_DIR, else from xsq/plugins beside the libxsq.so
//! this process loaded (where an install and a build folder both put them).

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use xsq::{Agent, Config, Env, Pair, Registry, Similarity, Status};

fn plugin_dir() -> String {
    if let Ok(dir) = std::env::var("XSQ_PLUGIN_DIR") {
        return dir;
    }
    assert_eq!(xsq::abi_version(), xsq::sys::XSQ_ABI_VERSION); // libxsq is loaded
    let maps = std::fs::read_to_string("/proc/self/maps").expect("cannot read /proc/self/maps");
    let lib = maps
        .lines()
        .filter_map(|line| line.find('/').map(|i| &line[i..]))
        .find(|path| {
            Path::new(path)
                .file_name()
                .map_or(false, |n| n.to_string_lossy().starts_with("libxsq.so"))
        })
        .expect("no libxsq.so is mapped in this process")
        .to_string();
    let dir = Path::new(&lib).parent().unwrap().join("xsq").join("plugins");
    assert!(
        dir.is_dir(),
        "{} (beside the libxsq loaded, {}) is not a folder: set XSQ_PLUGIN_DIR to the folder of the shipped plugins",
        dir.display(),
        lib
    );
    dir.to_string_lossy().into_owned()
}

fn options(steps: i64) -> Config {
    let mut c = Config::new().unwrap();
    c.set("train.steps", steps).unwrap();
    c
}

// Send for every handle; Sync only for the registry and similarities (the header's rules).
fn is_send<T: Send>() {}
fn is_sync<T: Sync>() {}
trait AmbiguousIfSync<A> {
    fn check() {}
}
impl<T: ?Sized> AmbiguousIfSync<()> for T {}
impl<T: ?Sized + Sync> AmbiguousIfSync<u8> for T {}

#[test]
fn handles_are_send_and_only_shareable_ones_are_sync() {
    is_send::<Config>();
    is_send::<Env>();
    is_send::<Agent>();
    is_send::<Registry>();
    is_send::<Similarity>();
    is_sync::<Registry>();
    is_sync::<Similarity>();
    // Each line fails to compile (ambiguous impl) if the type is Sync.
    <Config as AmbiguousIfSync<_>>::check();
    <Env as AmbiguousIfSync<_>>::check();
    <Agent as AmbiguousIfSync<_>>::check();
}

#[test]
fn versions_match_the_declarations() {
    assert_eq!(xsq::abi_version(), xsq::sys::XSQ_ABI_VERSION);
    assert!(!xsq::version().is_empty());
    // the crate's release is the loaded library's
    assert_eq!(xsq::version(), env!("CARGO_PKG_VERSION"));
    assert_eq!(Status::UNKNOWN_KEY.text(), unsafe {
        std::ffi::CStr::from_ptr(xsq::sys::xsq_status_string(xsq::sys::XSQ_ERR_UNKNOWN_KEY))
            .to_str()
            .unwrap()
    });
}

#[test]
fn config_values_round_trip_and_errors_name_the_key() {
    let mut c = Config::new().unwrap();
    c.set("alpha", 0.25).unwrap();
    c.set("train.steps", 1234).unwrap();
    c.set("epsilon.schedule", "constant").unwrap();
    c.set("train.eval_at_start", false).unwrap();
    c.set_from_string("gamma", "0.5").unwrap();
    assert_eq!(c.get_f64("alpha").unwrap(), 0.25);
    assert_eq!(c.get_i64("train.steps").unwrap(), 1234);
    assert_eq!(c.get_str("epsilon.schedule").unwrap(), "constant");
    assert!(!c.get_bool("train.eval_at_start").unwrap());
    assert_eq!(c.get_f64("gamma").unwrap(), 0.5);
    assert_eq!(c.get_f64("epsilon.end").unwrap(), 0.25, "an unset key has its default");

    let e = c.set("no.such.key", 1.0).unwrap_err();
    assert_eq!(e.status, Status::UNKNOWN_KEY);
    assert!(e.message.contains("no.such.key"), "{}", e);
    let e = c.set("alpha", "fast").unwrap_err();
    assert_eq!(e.status, Status::WRONG_TYPE);
    assert!(e.message.contains("alpha"), "{}", e);
    let e = c.set_from_string("train.steps", "many").unwrap_err();
    assert!(e.message.contains("train.steps"), "{}", e);
    let e = c.set("al\0pha", 1.0).unwrap_err();
    assert_eq!(e.status, Status::INVALID_ARGUMENT);
    assert!(e.message.contains("NUL byte at 2"), "{}", e);
    assert!(e.to_string().ends_with(&format!("({})", Status::INVALID_ARGUMENT.text())));

    let keys = Config::keys().unwrap();
    let alpha = keys.iter().find(|k| k.name == "alpha").expect("alpha in the schema");
    assert_eq!(alpha.type_name, "f64");
    assert!(!alpha.doc.is_empty());
}

#[test]
fn environments_fill_slices_and_report_bad_input() {
    let mut env = Env::scenario(1, None).unwrap();
    let (states, actions) = (env.num_states().unwrap(), env.num_actions().unwrap());
    assert_eq!(actions, 8);
    let features = env.state_features().unwrap();
    assert_eq!(features.len(), (states * env.state_dim().unwrap()) as usize);
    let mut short = vec![0.0; features.len() - 1];
    let e = env.state_features_into(&mut short).unwrap_err();
    assert_eq!(e.status, Status::BUFFER_TOO_SMALL);
    assert!(e.message.contains(&features.len().to_string()), "{}", e);
    let mut exact = vec![0.0; features.len()];
    assert_eq!(env.state_features_into(&mut exact).unwrap(), features.len());
    assert_eq!(exact, features);

    let (q, optimum) = env.solve(0.99).unwrap();
    assert_eq!(q.len(), (states * actions) as usize);
    assert_eq!(optimum, 94.0); // docs/gridworld.md: scenario 1 (map B) with 8 actions
    let start = env.start_state().unwrap();
    assert!(env.layout(Some(start)).unwrap().contains('@'));
    assert_eq!(env.state_id(-1, 0).unwrap_err().status, Status::OUT_OF_RANGE);

    assert_eq!(env.step(0).unwrap_err().status, Status::STATE, "a step before reset");
    env.seed(5).unwrap();
    let s = env.reset().unwrap();
    assert_eq!(s, start);
    let step = env.step(0).unwrap();
    assert!(step.state >= 0 && step.state < states);

    let e = Env::scenario(9, None).err().unwrap();
    assert!(e.message.contains('9'), "{}", e);
    let e = Env::from_map("S.\n.X\n..G\n", None).err().unwrap();
    assert_eq!(e.status, Status::PARSE);
    assert!(e.message.contains("line 2"), "{}", e);
    let e = Env::from_map_file("/nonexistent/map.txt", None).err().unwrap();
    assert_eq!(e.status, Status::IO);
    assert!(e.message.contains("/nonexistent/map.txt"), "{}", e);
    assert!(Env::types().iter().any(|t| t == "grid"));
    let mdp = Env::create("grid", None).unwrap().write_mdp().unwrap();
    let again = Env::from_mdp(&mdp, None).unwrap();
    assert_eq!(
        again.num_states().unwrap(),
        Env::create("grid", None).unwrap().num_states().unwrap()
    );
}

#[test]
fn training_callbacks_stop_cancel_and_carry_panics() {
    let mut env = Env::scenario(1, None).unwrap();
    let mut agent = Agent::new("q", &env, None).unwrap();
    assert!(Agent::algorithms().iter().any(|a| a == "xsq"));
    let mut points = Vec::new();
    agent
        .train_with(&mut env, Some(&options(5000)), |step, mean| {
            points.push((step, mean));
            points.len() < 3 // stop after the third evaluation
        })
        .unwrap();
    assert_eq!(points.iter().map(|p| p.0).collect::<Vec<_>>(), vec![0, 500, 1000]);
    assert_eq!(agent.steps().unwrap(), 1000);

    let mut agent = Agent::new("q", &env, None).unwrap();
    let e = agent
        .train_progress(&mut env, Some(&options(5000)), |_, _| true, 100, |steps| steps < 700)
        .unwrap_err();
    assert_eq!(e.status, Status::CANCELLED);
    assert_eq!(agent.steps().unwrap(), 700, "the agent keeps what it learned");
    let e = agent.train_progress(&mut env, None, |_, _| true, 0, |_| true).unwrap_err();
    assert_eq!(e.status, Status::OUT_OF_RANGE);
    assert!(e.message.contains("progress_every"), "{}", e);

    let mut agent = Agent::new("q", &env, None).unwrap();
    let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        agent.train_with(&mut env, Some(&options(5000)), |step, _| {
            assert!(step < 500, "stop at {}", step);
            true
        })
    }));
    assert!(caught.is_err(), "the callback's panic reaches the caller");
    assert_eq!(agent.steps().unwrap(), 500, "training stopped at the panic");

    let e = Agent::new("no_such_algorithm", &env, None).err().unwrap();
    assert_eq!(e.status, Status::UNKNOWN_NAME);
    assert!(e.message.contains("no_such_algorithm"), "{}", e);
}

#[test]
fn q_tables_cross_as_slices() {
    let env = Env::scenario(1, None).unwrap();
    let mut agent = Agent::new("q", &env, None).unwrap();
    let n = (agent.num_states().unwrap() * agent.num_actions().unwrap()) as usize;
    let values: Vec<f64> = (0..n).map(|i| i as f64 * 0.5).collect();
    agent.set_q_table(&values).unwrap();
    assert_eq!(agent.q_table().unwrap(), values);
    assert_eq!(agent.q_value(1, 2).unwrap(), values[8 + 2]);
    let mut out = vec![0.0; n];
    assert_eq!(agent.q_table_into(&mut out).unwrap(), n);
    assert_eq!(out, values);
    assert_eq!(agent.q_table_into(&mut out[..3]).unwrap_err().status, Status::BUFFER_TOO_SMALL);
    let e = agent.set_q_table(&values[..n - 1]).unwrap_err();
    assert!(e.message.contains("len"), "{}", e);
    agent.update(0, 1, 1.0, 2, false).unwrap();
    agent.update_next(0, 1, 1.0, 2, true, None, false).unwrap();
    assert_eq!(
        agent.update_next(0, 1, 1.0, 2, false, Some(99), false).unwrap_err().status,
        Status::OUT_OF_RANGE
    );
    assert!(!agent.needs_next_action().unwrap());
    agent.seed(3).unwrap();
    let a = agent.act_greedy(1).unwrap();
    assert_eq!(
        a,
        (0..8).max_by(|&x, &y| values[8 + x].partial_cmp(&values[8 + y]).unwrap()).unwrap() as i32
    );
}

#[test]
fn registries_load_plugins_and_report_refusals() {
    let registry = Registry::new().unwrap();
    assert!(registry.loaded().unwrap().is_empty());
    let added = registry.scan_folder(plugin_dir()).unwrap();
    assert!(added >= 1);
    let loaded = registry.loaded().unwrap();
    assert!(loaded.iter().any(|p| p.name == "inverse_distance"), "{:?}", loaded);

    let e = registry.load("/nonexistent/libxsq_none.so").unwrap_err();
    assert_eq!(e.status, Status::PLUGIN_NOT_LOADABLE);
    assert!(e.message.contains("/nonexistent/libxsq_none.so: cannot open"), "{}", e);
    let refused = registry.refused().unwrap();
    assert_eq!(refused.len(), 1);
    assert_eq!(refused[0].path, "/nonexistent/libxsq_none.so");
    assert_eq!(refused[0].error.status, Status::PLUGIN_NOT_LOADABLE);
    assert!(refused[0].error.message.starts_with("/nonexistent/libxsq_none.so"), "{:?}", refused);

    let e = registry.similarity("no_such_similarity", "").err().unwrap();
    assert_eq!(e.status, Status::UNKNOWN_NAME);
    assert!(e.message.contains("inverse_distance"), "lists the loaded names: {}", e);
    let e = registry.similarity("gaussian", "sigma=1").err().unwrap();
    assert_eq!(e.status, Status::PLUGIN_CREATE);
    assert!(e.message.contains("sigma"), "{}", e);

    let f = registry.similarity("gaussian", "").unwrap();
    drop(registry); // the instance keeps its library loaded
    assert_eq!(f.name().unwrap(), "gaussian");
    let (x, y, m) = ([0.0, 0.0], [0.3, 0.4], [1.0]);
    let p = Pair::new(&x, &m);
    let batch = [Pair::new(&x, &m), Pair::new(&y, &m)];
    let mut out = [0.0; 2];
    f.evaluate(&p, &batch, &mut out).unwrap();
    assert_eq!(out[0], 1.0);
    assert!(out[1] > 0.0 && out[1] < 1.0);
    let e = f.evaluate(&p, &batch, &mut out[..1]).unwrap_err();
    assert_eq!(e.status, Status::INVALID_ARGUMENT);
    let env = Env::scenario(1, None).unwrap();
    f.check_env(&env, 50, 1).unwrap();
    let e = f.radius(0.0).unwrap_err();
    assert_eq!(e.status, Status::OUT_OF_RANGE);
    assert_eq!(f.jaccard_bound(0.5).unwrap(), None);
    let js = Registry::default().unwrap().similarity("jaccard", "parts=state").unwrap();
    assert_eq!(js.jaccard_bound(0.5).unwrap(), Some(0.5 - 1e-9));
    assert_eq!(js.jaccard_bound(1.5).unwrap_err().status, Status::OUT_OF_RANGE);
    assert!(Registry::search_path().unwrap().contains('/'));
    let default = Registry::default().unwrap();
    drop(default); // borrowed: dropping it leaves the process-wide registry intact
    assert!(Registry::default().unwrap().loaded().is_ok());
}

/// Counts how often it is dropped: the callback state must be freed exactly once.
struct DropCounter(Arc<AtomicUsize>);
impl Drop for DropCounter {
    fn drop(&mut self) {
        self.0.fetch_add(1, Ordering::SeqCst);
    }
}

#[test]
fn closures_are_similarities_with_checked_values() {
    let drops = Arc::new(AtomicUsize::new(0));
    let guard = DropCounter(drops.clone());
    let f = Similarity::from_fn_with_radius(
        "near",
        move |p: &Pair, batch: &[Pair], out: &mut [f64]| {
            let _ = &guard;
            for (o, q) in out.iter_mut().zip(batch) {
                let d: f64 = p.state().iter().zip(q.state()).map(|(a, b)| (a - b).abs()).sum();
                *o = 1.0 / (1.0 + d);
            }
            Ok(())
        },
        |delta| Ok(Some((1.0 - delta) / delta)),
    )
    .unwrap();
    assert_eq!(f.name().unwrap(), "near");
    // libxsq widens a bound R to R + 1e-9 * (1 + R) against rounding.
    assert_eq!(f.radius(0.5).unwrap(), Some(1.0 + 1e-9 * 2.0));
    let (x, y, m) = ([0.0], [1.0], [0.0]);
    let mut out = [0.0; 2];
    f.evaluate(&Pair::new(&x, &m), &[Pair::new(&x, &m), Pair::new(&y, &m)], &mut out).unwrap();
    assert_eq!(out, [1.0, 0.5]);
    f.evaluate(&Pair::new(&x, &m), &[], &mut []).unwrap();

    let mut env = Env::scenario(1, None).unwrap();
    f.check_env(&env, 100, 2).unwrap();
    let mut agent = Agent::with_similarity("xsq", &env, None, &f).unwrap();
    drop(f); // the agent shares the instance
    assert_eq!(drops.load(Ordering::SeqCst), 0);
    agent.train(&mut env, Some(&options(1000))).unwrap();
    assert_eq!(agent.steps().unwrap(), 1000);
    drop(agent);
    assert_eq!(drops.load(Ordering::SeqCst), 1, "freed once, with the last holder");

    let bad = Similarity::from_fn("out_of_range", |_: &Pair, _: &[Pair], out: &mut [f64]| {
        out.iter_mut().for_each(|o| *o = 2.0);
        Ok(())
    })
    .unwrap();
    let e = bad.evaluate(&Pair::new(&x, &m), &[Pair::new(&y, &m)], &mut out[..1]).unwrap_err();
    assert_eq!(e.status, Status::NUMERIC);
    assert!(e.message.contains("out_of_range"), "{}", e);

    let failing = Similarity::from_fn("", |_: &Pair, _: &[Pair], _: &mut [f64]| {
        Err("no features here".to_string())
    })
    .unwrap();
    assert_eq!(failing.name().unwrap(), "callback");
    let e = failing.evaluate(&Pair::new(&x, &m), &[Pair::new(&y, &m)], &mut out[..1]).unwrap_err();
    assert_eq!(e.status, Status::CALLBACK);
    assert!(e.message.contains("no features here"), "{}", e);

    let panicking =
        Similarity::from_fn("p", |_: &Pair, _: &[Pair], _: &mut [f64]| panic!("boom")).unwrap();
    let e =
        panicking.evaluate(&Pair::new(&x, &m), &[Pair::new(&y, &m)], &mut out[..1]).unwrap_err();
    assert_eq!(e.status, Status::CALLBACK);
    assert!(e.message.contains("panicked: boom"), "{}", e);

    let drops = Arc::new(AtomicUsize::new(0));
    let guard = DropCounter(drops.clone());
    let e = Similarity::from_fn(&"x".repeat(65), move |_: &Pair, _: &[Pair], _: &mut [f64]| {
        let _ = &guard;
        Ok(())
    })
    .err()
    .unwrap();
    assert_eq!(e.status, Status::INVALID_ARGUMENT);
    assert_eq!(drops.load(Ordering::SeqCst), 1, "a failed creation frees the closure once");
}

#[test]
fn agents_train_on_their_own_threads_as_they_do_alone() {
    let run = |seed: i64| {
        let mut env = Env::scenario(2, None).unwrap();
        let mut agent = Agent::new("q", &env, None).unwrap();
        let mut o = options(3000);
        o.set("train.seed", seed).unwrap();
        agent.train(&mut env, Some(&o)).unwrap();
        agent.q_table().unwrap()
    };
    let alone: Vec<_> = (0..2).map(run).collect();
    // Collected so that both threads run before either is joined (clippy's needless_collect
    // would spawn and join them one after the other).
    #[allow(clippy::needless_collect)]
    let threads: Vec<_> = (0..2).map(|s| std::thread::spawn(move || run(s))).collect();
    let together: Vec<_> = threads.into_iter().map(|t| t.join().unwrap()).collect();
    assert_eq!(alone, together);
    // A handle moves to another thread (Send) and goes on there.
    let env = Env::scenario(2, None).unwrap();
    let agent = Agent::new("q", &env, None).unwrap();
    let steps = std::thread::spawn(move || {
        let (mut env, mut agent) = (env, agent);
        agent.train(&mut env, Some(&options(500))).unwrap();
        agent.steps().unwrap()
    });
    assert_eq!(steps.join().unwrap(), 500);
}

/// A corridor of 5 states: action 1 moves right, action 0 left; reaching state 4 ends the episode
/// with reward 1. `haunted` makes a step into that state fail, `panics` makes it panic.
struct Corridor {
    haunted: Option<i32>,
    panics: bool,
    _drops: Option<DropCounter>,
}

impl xsq::Model for Corridor {
    fn reset(&mut self, _random: u64) -> Result<i32, String> {
        Ok(0)
    }
    fn step(&mut self, state: i32, action: i32, _random: u64) -> Result<(i32, f64, bool), String> {
        let next = if action == 1 { state + 1 } else { (state - 1).max(0) };
        if Some(next) == self.haunted {
            if self.panics {
                panic!("state {} panics", next);
            }
            return Err(format!("state {} is haunted", next));
        }
        Ok((next, if next == 4 { 1.0 } else { 0.0 }, next == 4))
    }
}

fn corridor(haunted: Option<i32>, panics: bool, drops: Option<DropCounter>) -> xsq::Result<Env> {
    let states: Vec<f64> = (0..5).map(f64::from).collect();
    Env::from_model(5, 2, &states, &[-1.0, 1.0], 20, Corridor { haunted, panics, _drops: drops })
}

#[test]
fn rust_models_are_environments() {
    let drops = Arc::new(AtomicUsize::new(0));
    let mut env = corridor(None, false, Some(DropCounter(drops.clone()))).unwrap();
    assert_eq!(
        (env.num_states().unwrap(), env.num_actions().unwrap(), env.state_dim().unwrap()),
        (5, 2, 1)
    );
    assert_eq!(env.reset().unwrap(), 0);
    assert_eq!(
        env.step(1).unwrap(),
        xsq::Step { state: 1, reward: 0.0, terminated: false, truncated: false }
    );
    let mut agent = Agent::new("q", &env, None).unwrap();
    let mut o = options(3000);
    o.set("train.eval_every", 0).unwrap();
    agent.train(&mut env, Some(&o)).unwrap();
    assert_eq!(agent.evaluate(&mut env, 5, 1).unwrap(), 1.0, "the greedy policy walks right");
    let e = env.solve(0.9).unwrap_err();
    assert_eq!(e.status, Status::INVALID_ARGUMENT, "no exact model: {}", e);
    drop(agent);
    assert_eq!(drops.load(Ordering::SeqCst), 0);
    drop(env);
    assert_eq!(drops.load(Ordering::SeqCst), 1, "the model lives as long as its environment");

    let mut env = corridor(Some(3), false, None).unwrap();
    let mut agent = Agent::new("q", &env, None).unwrap();
    let e = agent.train(&mut env, Some(&options(3000))).unwrap_err();
    assert_eq!(e.status, Status::CALLBACK);
    assert!(
        e.message.contains("step callback returned 1")
            && e.message.ends_with(": state 3 is haunted"),
        "{}",
        e
    );
    env.reset().unwrap();
    env.step(1).unwrap();
    env.step(1).unwrap();
    let e = env.step(1).unwrap_err();
    assert!(e.message.ends_with(": state 3 is haunted"), "{}", e);
    env.reset().unwrap();
    assert_eq!(env.step(1).unwrap().state, 1, "the failure does not stick to later calls");

    let mut env = corridor(Some(2), true, None).unwrap();
    let mut agent = Agent::new("q", &env, None).unwrap();
    let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        agent.train(&mut env, Some(&options(3000)))
    }));
    let payload = caught.expect_err("the model's panic reaches the caller");
    assert_eq!(payload.downcast_ref::<String>().map(String::as_str), Some("state 2 panics"));
    assert_eq!(env.reset().unwrap(), 0, "the environment stays usable");

    let e = Env::from_model(
        5,
        2,
        &[0.0; 7],
        &[0.0; 2],
        20,
        Corridor { haunted: None, panics: false, _drops: None },
    )
    .err()
    .unwrap();
    assert!(e.message.contains("7 state features are not 5 rows"), "{}", e);
    let e = Env::from_model(
        0,
        2,
        &[],
        &[0.0; 2],
        20,
        Corridor { haunted: None, panics: false, _drops: None },
    )
    .err()
    .unwrap();
    assert!(e.message.contains("num_states"), "{}", e);
}

#[test]
fn checkpoints_resume_the_run_bit_for_bit() {
    let mut env = Env::scenario(1, None).unwrap();
    assert_eq!(env.failure_return().unwrap(), Some(-200.0));
    // The reference: one run of 5000 steps.
    let mut whole = Agent::new("xsq", &env, None).unwrap();
    let mut whole_curve = Vec::new();
    whole
        .train_with(&mut env, Some(&options(5000)), |s, m| {
            whole_curve.push((s, m));
            true
        })
        .unwrap();
    let want = whole.q_table().unwrap();

    // 3000 steps, a checkpoint, 2000 more of the loaded agent: the same table and the rest of the
    // curve (no evaluation at the start of the resumed part).
    let mut first = Agent::new("xsq", &env, None).unwrap();
    let mut curve = Vec::new();
    first
        .train_with(&mut env, Some(&options(3000)), |s, m| {
            curve.push((s, m));
            true
        })
        .unwrap();
    let dir = std::env::temp_dir().join(format!("xsq-rust-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("xsq.ckpt");
    first.save(&path).unwrap();
    let mut loaded = Agent::load(&path, &env).unwrap();
    assert_eq!(loaded.algorithm().unwrap(), "xsq");
    assert_eq!(loaded.steps().unwrap(), 3000);
    loaded
        .train_resume_with(&mut env, 2000, |s, m| {
            curve.push((s, m));
            true
        })
        .unwrap();
    assert!(
        loaded.q_table().unwrap() == want,
        "train(3000), save, load, resume(2000) != train(5000)"
    );
    assert_eq!(curve, whole_curve);
    let mut progress = Vec::new();
    first
        .train_resume_progress(
            &mut env,
            2000,
            |_, _| true,
            1000,
            |s| {
                progress.push(s);
                true
            },
        )
        .unwrap();
    assert_eq!(progress, vec![4000, 5000], "progress counts the whole run");
    assert!(first.q_table().unwrap() == want);

    // Through a registry, and with a similarity instance of the saved one's name.
    let registry = Registry::new().unwrap();
    registry.scan_folder(plugin_dir()).unwrap();
    let mut via = Agent::load_with_registry(&path, &env, &registry).unwrap();
    via.train_resume(&mut env, 2000).unwrap();
    assert!(via.q_table().unwrap() == want);
    let e = Agent::load_with_registry(&path, &env, &Registry::new().unwrap()).err().unwrap();
    assert_eq!(e.status, Status::UNKNOWN_NAME, "{}", e);
    let f = registry.similarity("inverse_distance", "").unwrap();
    let mut own = Agent::with_similarity("xsq", &env, None, &f).unwrap();
    own.train(&mut env, Some(&options(1000))).unwrap();
    let own_path = dir.join("own.ckpt");
    own.save(&own_path).unwrap();
    let mut back = Agent::load_with_similarity(&own_path, &env, &f).unwrap();
    back.train_resume(&mut env, 500).unwrap();
    own.train_resume(&mut env, 500).unwrap();
    assert!(back.q_table().unwrap() == own.q_table().unwrap());
    let g = registry.similarity("gaussian", "").unwrap();
    let e = Agent::load_with_similarity(&own_path, &env, &g).err().unwrap();
    assert!(e.status == Status::INVALID_ARGUMENT && e.message.contains("gaussian"), "{}", e);

    // What fails, naming what.
    let mut fresh = Agent::new("q", &env, None).unwrap();
    assert_eq!(fresh.train_resume(&mut env, 10).unwrap_err().status, Status::STATE);
    let missing = dir.join("none.ckpt");
    let e = Agent::load(&missing, &env).err().unwrap();
    assert!(e.status == Status::IO && e.message.contains("none.ckpt"), "{}", e);
    let junk = dir.join("junk.ckpt");
    std::fs::write(&junk, b"not a checkpoint").unwrap();
    let e = Agent::load(&junk, &env).err().unwrap();
    assert!(e.status == Status::PARSE && e.message.contains("junk.ckpt"), "{}", e);
    let mut other = Env::scenario(2, None).unwrap();
    assert_eq!(Agent::load(&path, &other).err().unwrap().status, Status::INVALID_ARGUMENT);
    assert_eq!(loaded.train_resume(&mut other, 10).unwrap_err().status, Status::INVALID_ARGUMENT);
    let e = first.save(dir.join("no/such/folder/x.ckpt")).unwrap_err();
    assert!(e.status == Status::IO && e.message.contains("no/such/folder"), "{}", e);
    assert_eq!(first.save("a\0b").unwrap_err().status, Status::INVALID_ARGUMENT);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn update_next_without_a_next_action_is_not_action_zero() {
    // SARSA needs the next action on a non-terminal update: None is "not given" (-1 across the
    // ABI) and is refused; Some(0) is a real action and is accepted.
    let env = Env::scenario(1, None).unwrap();
    let mut agent = Agent::new("sarsa", &env, None).unwrap();
    let e = agent.update_next(0, 0, -1.0, 1, false, None, false).unwrap_err();
    assert_eq!(e.status, Status::INVALID_ARGUMENT, "{}", e);
    assert_eq!(agent.q_table().unwrap()[0], 0.0, "a refused update leaves the table as it was");
    agent.update_next(0, 0, -1.0, 1, false, Some(0), true).unwrap();
    assert_ne!(agent.q_table().unwrap()[0], 0.0);
    agent.update_next(0, 1, -1.0, 1, true, None, false).unwrap(); // terminal: none needed
}

#[test]
fn seeds_keep_all_64_bits() {
    // With epsilon 1 every action is a draw of the agent's stream: seeds 0 and 2^32 (equal in
    // their low 32 bits) must give different sequences, and the same seed the same sequence.
    let env = Env::scenario(1, None).unwrap();
    let mut c = Config::new().unwrap();
    c.set("epsilon.schedule", "constant").unwrap();
    c.set("epsilon.start", 1.0).unwrap();
    let actions = |seed: u64| -> Vec<i32> {
        let mut agent = Agent::new("q", &env, Some(&c)).unwrap();
        agent.seed(seed).unwrap();
        (0..32).map(|_| agent.act(0).unwrap()).collect()
    };
    assert_eq!(actions(1 << 32), actions(1 << 32));
    assert_ne!(actions(0), actions(1 << 32));
}

// evaluate is refused up front on an environment of another shape, as train is, naming both.
#[test]
fn evaluate_refuses_an_environment_of_another_shape() {
    let mut small = Env::scenario(1, None).unwrap();
    let big = Env::scenario(3, None).unwrap();
    let agent = Agent::new("q", &big, None).unwrap();
    let e = agent.evaluate(&mut small, 3, 0).unwrap_err();
    assert_eq!(e.status, Status::INVALID_ARGUMENT);
    for part in ["xsq_agent_evaluate", "351 x 8", "39 states and 8 actions"] {
        assert!(e.message.contains(part), "{}", e);
    }
}
