//! The driver: generate an input, check it inside `catch_unwind`, count what happened.

use std::cell::{Cell, RefCell};
use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::Once;
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// What checking one input found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// The decoder or loader accepted it and every invariant held.
    Accepted,
    /// It was refused; the kind of refusal (the decoder's own error kind).
    Refused(&'static str),
    /// An invariant broke: its name and what was seen.
    Broken {
        /// The invariant.
        invariant: &'static str,
        /// The values that broke it.
        detail: String,
    },
}

/// One thing under test: a generator of inputs and a checker.
pub trait FuzzTarget {
    /// The target's name on the command line.
    const NAME: &'static str;
    /// The ChaCha stream of this target, so that `--target all` and a single target give
    /// the same inputs for the same seed.
    const STREAM: u64;
    /// Replace `input` with the next input; returns the strategy that made it.
    fn generate(&mut self, rng: &mut ChaCha8Rng, input: &mut Vec<u8>) -> &'static str;
    /// Decode `input` and check the invariants.
    fn check(&mut self, input: &[u8]) -> Verdict;
    /// Rebuild any state a panic may have left half-updated.
    fn recover(&mut self);
    /// Counters of the target's own (e.g. the judge's dispositions), for the report.
    fn extra(&self) -> BTreeMap<String, u64> {
        BTreeMap::new()
    }
}

/// Per-strategy counts.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct StrategyCounts {
    /// Inputs it made.
    pub inputs: u64,
    /// Of those, accepted.
    pub accepted: u64,
    /// Time spent generating and checking them, s.
    pub time_s: f64,
}

/// An input that panicked or broke an invariant, as saved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Failure {
    /// "panic" or the invariant's name.
    pub kind: String,
    /// The input's index in the run, from 0.
    pub index: u64,
    /// The strategy that made it.
    pub strategy: &'static str,
    /// The panic message and location, or the invariant's detail.
    pub message: String,
    /// Where the input was written (None: not saved, past `max_saved` or write failed).
    pub file: Option<PathBuf>,
}

/// The result of one target's run.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TargetReport {
    /// The target.
    pub target: &'static str,
    /// The seed.
    pub seed: u64,
    /// Inputs checked.
    pub inputs: u64,
    /// Accepted (every invariant held).
    pub accepted: u64,
    /// Refused by the decoder or loader.
    pub refused: u64,
    /// Refusals by kind.
    pub refused_by_kind: BTreeMap<&'static str, u64>,
    /// Inputs whose check panicked (must be 0).
    pub panics: u64,
    /// Inputs that broke an invariant (must be 0), by invariant.
    pub invariant_failures: BTreeMap<&'static str, u64>,
    /// Inputs and acceptances by the strategy that made them.
    pub by_strategy: BTreeMap<&'static str, StrategyCounts>,
    /// The target's own counters.
    pub extra: BTreeMap<String, u64>,
    /// The first failures, saved.
    pub failures: Vec<Failure>,
    /// Wall time of the run, s.
    pub elapsed_s: f64,
    /// Inputs per second.
    pub inputs_per_s: f64,
}

impl TargetReport {
    /// True when nothing panicked and no invariant broke.
    pub fn clean(&self) -> bool {
        self.panics == 0 && self.invariant_failures.values().all(|n| *n == 0)
    }
}

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Inputs to check.
    pub inputs: u64,
    /// Seed of the generator.
    pub seed: u64,
    /// Where failing inputs are written.
    pub failure_dir: PathBuf,
    /// Failing inputs saved at most (the rest are only counted).
    pub max_saved: usize,
    /// Print a progress line to stderr every this many inputs (0: never).
    pub progress_every: u64,
}

thread_local! {
    /// Set while a target checks an input: the hook then keeps the message quietly.
    static IN_CHECK: Cell<bool> = const { Cell::new(false) };
    static PANIC_MESSAGE: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Install (once per process) a panic hook that, inside a check, records the message and
/// location instead of printing them; outside a check it hands over to the previous hook
/// (so a failing test still reports normally).
pub fn install_panic_hook() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if IN_CHECK.with(Cell::get) {
                let payload = info.payload();
                let text = payload
                    .downcast_ref::<&str>()
                    .map(|s| (*s).to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "(non-string panic payload)".into());
                let location = info
                    .location()
                    .map(|l| format!(" at {}:{}:{}", l.file(), l.line(), l.column()))
                    .unwrap_or_default();
                PANIC_MESSAGE.with(|m| *m.borrow_mut() = Some(format!("{text}{location}")));
            } else {
                previous(info);
            }
        }));
    });
}

/// Check one input outside the generator: the verdict, or the panic message.
pub fn check_one<T: FuzzTarget>(target: &mut T, input: &[u8]) -> Result<Verdict, String> {
    install_panic_hook();
    IN_CHECK.with(|c| c.set(true));
    let result = catch_unwind(AssertUnwindSafe(|| target.check(input)));
    IN_CHECK.with(|c| c.set(false));
    result.map_err(|_| {
        PANIC_MESSAGE
            .with(|m| m.borrow_mut().take())
            .unwrap_or_else(|| "(no message)".into())
    })
}

fn save(
    dir: &Path,
    target: &str,
    seed: u64,
    index: u64,
    kind: &str,
    input: &[u8],
) -> Option<PathBuf> {
    std::fs::create_dir_all(dir).ok()?;
    let path = dir.join(format!(
        "efds-fuzz-{target}-seed{seed}-input{index}-{kind}.bin"
    ));
    std::fs::write(&path, input).ok()?;
    Some(path)
}

/// Run `target` for `options.inputs` inputs.
pub fn run_target<T: FuzzTarget>(target: &mut T, options: &RunOptions) -> TargetReport {
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    rng.set_stream(T::STREAM);
    let mut report = TargetReport {
        target: T::NAME,
        seed: options.seed,
        ..TargetReport::default()
    };
    let mut input = Vec::with_capacity(4096);
    let started = Instant::now();
    for index in 0..options.inputs {
        let input_started = Instant::now();
        let strategy = target.generate(&mut rng, &mut input);
        let counts = report.by_strategy.entry(strategy).or_default();
        counts.inputs += 1;
        report.inputs += 1;
        let failure = match check_one(target, &input) {
            Ok(Verdict::Accepted) => {
                report.accepted += 1;
                counts.accepted += 1;
                None
            }
            Ok(Verdict::Refused(kind)) => {
                report.refused += 1;
                *report.refused_by_kind.entry(kind).or_default() += 1;
                None
            }
            Ok(Verdict::Broken { invariant, detail }) => {
                *report.invariant_failures.entry(invariant).or_default() += 1;
                Some((invariant.to_string(), detail))
            }
            Err(message) => {
                report.panics += 1;
                target.recover();
                Some(("panic".to_string(), message))
            }
        };
        counts.time_s += input_started.elapsed().as_secs_f64();
        if let Some((kind, message)) = failure {
            if report.failures.len() < options.max_saved {
                let file = save(
                    &options.failure_dir,
                    T::NAME,
                    options.seed,
                    index,
                    &kind,
                    &input,
                );
                report.failures.push(Failure {
                    kind,
                    index,
                    strategy,
                    message,
                    file,
                });
            }
        }
        if options.progress_every > 0 && (index + 1) % options.progress_every == 0 {
            eprintln!(
                "efds-fuzz: {}: {} inputs, {} accepted, {} panics, {:.0} s",
                T::NAME,
                index + 1,
                report.accepted,
                report.panics,
                started.elapsed().as_secs_f64()
            );
        }
    }
    report.elapsed_s = started.elapsed().as_secs_f64();
    report.inputs_per_s = if report.elapsed_s > 0.0 {
        report.inputs as f64 / report.elapsed_s
    } else {
        0.0
    };
    report.extra = target.extra();
    report
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use rand::Rng;

    /// Panics on inputs starting with 0xFF, refuses odd lengths, accepts the rest.
    struct Toy;

    impl FuzzTarget for Toy {
        const NAME: &'static str = "toy";
        const STREAM: u64 = 99;
        fn generate(&mut self, rng: &mut ChaCha8Rng, input: &mut Vec<u8>) -> &'static str {
            input.clear();
            input.resize(rng.gen_range(1..4), 0);
            rng.fill(input.as_mut_slice());
            "random"
        }
        fn check(&mut self, input: &[u8]) -> Verdict {
            assert!(input[0] != 0xFF, "toy panic");
            if input.len() % 2 == 1 {
                Verdict::Refused("odd")
            } else {
                Verdict::Accepted
            }
        }
        fn recover(&mut self) {}
    }

    #[test]
    fn panics_are_caught_counted_and_saved() {
        let dir = std::env::temp_dir().join(format!("efds-fuzz-run-test-{}", std::process::id()));
        let options = RunOptions {
            inputs: 5_000,
            seed: 3,
            failure_dir: dir.clone(),
            max_saved: 2,
            progress_every: 0,
        };
        let report = run_target(&mut Toy, &options);
        assert_eq!(report.inputs, 5_000);
        assert!(report.panics > 0);
        assert_eq!(
            report.accepted + report.refused + report.panics,
            report.inputs
        );
        assert!(!report.clean());
        assert_eq!(report.failures.len(), 2);
        let saved = report.failures[0].file.as_ref().unwrap();
        assert_eq!(std::fs::read(saved).unwrap()[0], 0xFF);
        assert!(report.failures[0].message.contains("toy panic"));
        // The same seed gives the same run.
        let again = run_target(&mut Toy, &options);
        assert_eq!(again.panics, report.panics);
        assert_eq!(again.accepted, report.accepted);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
