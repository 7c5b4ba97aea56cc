//! A small seeded mutational fuzzer for the readers' tests (`tests/fuzz_*.rs` of each crate
//! that owns a reader), run by `cargo test`.
//!
//! [`Mutator`] derives mutants from real example files: bit flips, byte inserts and
//! deletes, chunk and line duplication, line deletion, truncation, and numbers replaced by
//! extremes (`1e308`, `-0`, `NaN`, `inf`, huge counts, …). [`fuzz`] parses each mutant on a
//! worker thread under a deadline and asserts:
//! - **no panic** (the worker catches it; the test fails naming the mutant);
//! - **no hang**: each parse finishes within the deadline;
//! - **bounded memory**: with [`MemoryLimit`] hooks to the test binary's global allocator
//!   (the `cap` crate's `Cap<System>` in every `tests/fuzz_*.rs`: this crate forbids
//!   `unsafe`), an allocation that would take a parse above its limit is refused, so a
//!   runaway parse aborts the test binary ("memory allocation of N bytes failed") instead of
//!   eating the machine.
//!
//! A mutant that panics or hangs is written to the system temporary folder and its path is
//! in the message, so it can be replayed; set `HANDOVER_FUZZ_VERBOSE=1` to print each
//! mutant's mutations before it is parsed (to find the one a memory abort came from). Randomness is a seeded SplitMix64: the same seed gives
//! the same mutants on every machine.

use std::time::Duration;

/// A seeded SplitMix64 generator (Steele, Lea and Flood 2014): small, fast, reproducible.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// A number in `0..n` (0 for `n = 0`).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next_u64() % n as u64) as usize
        }
    }
}

/// Numbers a mutant puts in place of a number of the seed file.
pub const EXTREME_NUMBERS: [&str; 22] = [
    "1e308",
    "-1e308",
    "1e309",
    "-0",
    "-0.0",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "1e-320",
    "0",
    "-1",
    "18446744073709551615",
    "9223372036854775807",
    "-9223372036854775808",
    "4294967295",
    "2147483648",
    "99999999999999999999999",
    "1e9",
    "100000000",
    "0x10",
    "1.7976931348623157e308",
];

/// Bytes a mutant inserts: separators and syntax of the formats under test.
const INTERESTING_BYTES: &[u8] = b",\n\r\"'[]{}=#:.-+e0123456789 \t\\/\0";

/// Derives mutants from seed files.
#[derive(Debug, Clone)]
pub struct Mutator {
    rng: SplitMix64,
}

impl Mutator {
    /// A mutator from `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            rng: SplitMix64::new(seed),
        }
    }

    /// The generator (to pick seeds with the same stream).
    pub fn rng(&mut self) -> &mut SplitMix64 {
        &mut self.rng
    }

    /// A mutant of `seed`: one to three mutations, described in the returned text.
    pub fn mutate(&mut self, seed: &[u8]) -> (Vec<u8>, String) {
        let mut v = seed.to_vec();
        let mut what = Vec::new();
        for _ in 0..1 + self.rng.below(3) {
            what.push(self.mutate_once(&mut v));
        }
        (v, what.join(", "))
    }

    fn mutate_once(&mut self, v: &mut Vec<u8>) -> String {
        let n = v.len();
        match self.rng.below(10) {
            0 if n > 0 => {
                let i = self.rng.below(n);
                let bit = self.rng.below(8);
                v[i] ^= 1 << bit;
                format!("bit {bit} of byte {i} flipped")
            }
            1 => {
                let i = self.rng.below(n + 1);
                let b = INTERESTING_BYTES[self.rng.below(INTERESTING_BYTES.len())];
                v.insert(i, b);
                format!("byte {b:#04x} inserted at {i}")
            }
            2 if n > 0 => {
                let i = self.rng.below(n);
                let len = 1 + self.rng.below(8.min(n - i));
                v.drain(i..i + len);
                format!("{len} bytes deleted at {i}")
            }
            3 if n > 0 => {
                let i = self.rng.below(n);
                let len = 1 + self.rng.below(256.min(n - i));
                let chunk: Vec<u8> = v[i..i + len].to_vec();
                let at = self.rng.below(n + 1);
                let times = 1 + self.rng.below(4);
                for _ in 0..times {
                    v.splice(at..at, chunk.iter().copied());
                }
                format!("{len} bytes at {i} copied {times}× to {at}")
            }
            4..=6 => self.replace_number(v),
            7 if n > 0 => {
                let i = self.rng.below(n);
                v.truncate(i);
                format!("truncated to {i} bytes")
            }
            8 => {
                let lines = line_starts(v);
                let k = self.rng.below(lines.len());
                let (s, e) = line_span(v, &lines, k);
                if self.rng.below(2) == 0 {
                    v.drain(s..e);
                    format!("line {} deleted", k + 1)
                } else {
                    let line: Vec<u8> = v[s..e].to_vec();
                    let times = 1 + self.rng.below(50);
                    for _ in 0..times {
                        v.splice(e..e, line.iter().copied());
                    }
                    format!("line {} repeated {times}×", k + 1)
                }
            }
            _ => self.replace_number(v),
        }
    }

    /// Replaces a random number of `v` (digits with sign, point and exponent) by an extreme.
    fn replace_number(&mut self, v: &mut Vec<u8>) -> String {
        let starts: Vec<usize> = (0..v.len())
            .filter(|&i| v[i].is_ascii_digit() && (i == 0 || !is_number_byte(v[i - 1])))
            .collect();
        if starts.is_empty() {
            return "no number to replace".to_owned();
        }
        let s = starts[self.rng.below(starts.len())];
        let s = if s > 0 && (v[s - 1] == b'-' || v[s - 1] == b'+') {
            s - 1
        } else {
            s
        };
        let mut e = s + 1;
        while e < v.len() && is_number_byte(v[e]) {
            e += 1;
        }
        let x = EXTREME_NUMBERS[self.rng.below(EXTREME_NUMBERS.len())];
        v.splice(s..e, x.bytes());
        format!("number at {s} replaced by {x}")
    }
}

fn is_number_byte(b: u8) -> bool {
    b.is_ascii_digit() || matches!(b, b'.' | b'e' | b'E' | b'-' | b'+')
}

fn line_starts(v: &[u8]) -> Vec<usize> {
    let mut s = vec![0];
    s.extend(
        v.iter()
            .enumerate()
            .filter(|(_, b)| **b == b'\n')
            .map(|(i, _)| i + 1)
            .filter(|&i| i < v.len()),
    );
    s
}

fn line_span(v: &[u8], starts: &[usize], k: usize) -> (usize, usize) {
    let s = starts[k];
    let e = starts.get(k + 1).copied().unwrap_or(v.len());
    (s, e)
}

/// Hooks to the test binary's limiting global allocator (see the module docs).
#[derive(Debug, Clone, Copy)]
pub struct MemoryLimit {
    /// Bytes allocated now.
    pub allocated: fn() -> usize,
    /// Sets the most bytes that may be allocated in total (`usize::MAX`: no limit).
    pub set_limit: fn(usize),
    /// Most bytes one parse may allocate above what was allocated before it.
    pub max_parse_bytes: usize,
}

/// Limits of one [`fuzz`] campaign.
#[derive(Debug, Clone, Copy)]
pub struct FuzzLimits {
    /// Longest accepted time of one parse.
    pub deadline: Duration,
    /// The memory limit per parse, if the test binary has a limiting allocator.
    pub memory: Option<MemoryLimit>,
}

impl Default for FuzzLimits {
    /// 10 s per parse, no memory limit.
    fn default() -> Self {
        Self {
            deadline: Duration::from_secs(10),
            memory: None,
        }
    }
}

/// What a [`fuzz`] campaign did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FuzzReport {
    /// Mutants parsed.
    pub mutants: usize,
    /// Mutants the reader accepted (the rest it refused with an error).
    pub accepted: usize,
}

/// Parses `mutants` mutants of `seeds` (`(name, bytes)`, picked at random) with `parse`,
/// which returns `Ok` when the reader accepted the input and `Err` when it refused it.
/// Mutants are parsed one at a time, each on its own thread.
///
/// # Panics
/// When a parse panics or exceeds `limits.deadline`: the message names the reader, the
/// seed file, the mutations and the file the mutant was saved to. A parse that exceeds the
/// memory limit aborts the process (the allocator refuses the allocation).
pub fn fuzz<F>(
    reader: &str,
    seeds: &[(String, Vec<u8>)],
    mutants: usize,
    seed: u64,
    limits: FuzzLimits,
    parse: F,
) -> FuzzReport
where
    F: Fn(&[u8]) -> Result<(), String> + Send + Sync + 'static,
{
    assert!(!seeds.is_empty(), "{reader}: no seed file");
    let verbose = std::env::var_os("HANDOVER_FUZZ_VERBOSE").is_some();
    let parse = std::sync::Arc::new(parse);
    let mut m = Mutator::new(seed);
    let mut report = FuzzReport::default();
    for k in 0..mutants {
        let (name, bytes) = &seeds[m.rng().below(seeds.len())];
        let (mutant, what) = m.mutate(bytes);
        if verbose {
            eprintln!("{reader}: mutant {k} of {name}: {what}");
        }
        let input = std::sync::Arc::new(mutant);
        let (tx, rx) = std::sync::mpsc::channel();
        let (p, inp) = (parse.clone(), input.clone());
        if let Some(mem) = &limits.memory {
            (mem.set_limit)((mem.allocated)().saturating_add(mem.max_parse_bytes));
        }
        std::thread::Builder::new()
            .name(format!("fuzz-{reader}-{k}"))
            .spawn(move || {
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| p(&inp)));
                let _ = tx.send(r.map_err(|e| {
                    e.downcast_ref::<String>()
                        .cloned()
                        .or_else(|| e.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                        .unwrap_or_else(|| "non-string panic".to_owned())
                }));
            })
            .expect("spawn a fuzz worker");
        let result = rx.recv_timeout(limits.deadline);
        if let Some(mem) = &limits.memory {
            (mem.set_limit)(usize::MAX);
        }
        let fail = |why: String| -> ! {
            let path = std::env::temp_dir().join(format!("fuzz-{reader}-seed{seed}-{k}.bin"));
            let _ = std::fs::write(&path, input.as_slice());
            panic!(
                "{reader}: mutant {k} of {name} ({what}) {why}; saved to {}",
                path.display()
            )
        };
        match result {
            Ok(Ok(accepted)) => report.accepted += usize::from(accepted.is_ok()),
            Ok(Err(panic)) => fail(format!("panicked: {panic}")),
            Err(_) => fail(format!("did not finish within {:?}", limits.deadline)),
        }
        report.mutants += 1;
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mutants_are_reproducible_and_differ_from_the_seed() {
        let seed = b"t_s,x\n0.0,1.5\n0.1,2.5\n".to_vec();
        let a: Vec<_> = {
            let mut m = Mutator::new(3);
            (0..50).map(|_| m.mutate(&seed)).collect()
        };
        let b: Vec<_> = {
            let mut m = Mutator::new(3);
            (0..50).map(|_| m.mutate(&seed)).collect()
        };
        assert_eq!(a, b);
        assert!(a.iter().filter(|(v, _)| *v != seed).count() > 40);
        assert!(a.iter().any(|(v, _)| {
            EXTREME_NUMBERS
                .iter()
                .any(|x| String::from_utf8_lossy(v).contains(x) && !x.chars().all(|c| c == '0'))
        }));
    }

    #[test]
    fn a_panicking_reader_is_reported_with_its_mutant() {
        let seeds = vec![("s".to_owned(), b"1,2,3\n".to_vec())];
        let r = std::panic::catch_unwind(|| {
            fuzz("toy", &seeds, 20, 1, FuzzLimits::default(), |b: &[u8]| {
                assert!(b.len() < 3, "too long");
                Ok(())
            })
        });
        let msg = r.unwrap_err();
        let msg = msg.downcast_ref::<String>().unwrap();
        assert!(msg.starts_with("toy: mutant 0 of s ("), "{msg}");
        assert!(msg.contains("panicked: too long"), "{msg}");
    }

    #[test]
    fn a_hanging_reader_is_reported() {
        let seeds = vec![("s".to_owned(), b"1".to_vec())];
        let limits = FuzzLimits {
            deadline: Duration::from_millis(50),
            ..FuzzLimits::default()
        };
        let r = std::panic::catch_unwind(|| {
            fuzz("slow", &seeds, 1, 1, limits, |_: &[u8]| {
                std::thread::sleep(Duration::from_millis(500));
                Ok(())
            })
        });
        let msg = r.unwrap_err();
        assert!(
            msg.downcast_ref::<String>()
                .unwrap()
                .contains("did not finish within 50ms")
        );
    }
}
