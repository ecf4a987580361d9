//! Trains XSQ-Learning on built-in scenario 3 and prints every number exactly, as
//! examples/train_xsq.c does: the learning curve, the final greedy return and a checksum of the
//! Q-table, each double as its IEEE-754 bits in hex with a readable decimal beside it. ctest checks
//! that the lines equal the C program's bit for bit.
//!
//!     cargo run --example train_xsq -- [seed] [steps]

fn fnv1a64(values: &[f64]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for v in values {
        for byte in v.to_bits().to_le_bytes() {
            h ^= u64::from(byte);
            h = h.wrapping_mul(0x100000001b3);
        }
    }
    h
}

fn run(seed: u64, steps: i64) -> xsq::Result<()> {
    let mut env = xsq::Env::scenario(3, None)?;
    let mut agent = xsq::Agent::new("xsq", &env, None)?; // defaults: the paper's XSQ settings
    let mut options = xsq::Config::new()?;
    options.set("train.steps", steps)?;
    options.set("train.seed", seed as i64)?;

    println!(
        "xsq on scenario 3: {} states, {} actions, seed {}, {} steps",
        env.num_states()?,
        env.num_actions()?,
        seed,
        steps
    );
    agent.train_with(&mut env, Some(&options), |step, mean_return| {
        println!("eval {} {:016x} ({})", step, mean_return.to_bits(), mean_return);
        true // go on
    })?;
    let greedy = agent.evaluate(&mut env, 21, seed)?;
    println!("greedy {:016x} ({})", greedy.to_bits(), greedy);
    let q = agent.q_table()?;
    println!("q {} values, fnv1a64 {:016x}", q.len(), fnv1a64(&q));
    Ok(())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seed = args.get(1).map_or(0, |s| s.parse().expect("seed: an unsigned integer"));
    let steps = args.get(2).map_or(80000, |s| s.parse().expect("steps: an integer"));
    if xsq::abi_version() != xsq::sys::XSQ_ABI_VERSION {
        eprintln!(
            "libxsq ABI {} loaded, the binding is for ABI {}",
            xsq::abi_version(),
            xsq::sys::XSQ_ABI_VERSION
        );
        std::process::exit(1);
    }
    if let Err(e) = run(seed, steps) {
        eprintln!("train_xsq: {}", e);
        std::process::exit(1);
    }
}
