//! Helpers shared by the helm's integration tests: locating `shared/fixtures`, random
//! problems, and a brute-force solver to check the real one against.
#![allow(dead_code)]

use std::path::PathBuf;

use backseat_helm::build::SplitMix64;
use backseat_helm::ivp::{Domain, IvpFunction, Piece};

/// The helm package's directory, read when the test runs (cargo sets
/// `CARGO_MANIFEST_DIR` for it) so that a test binary reused from a build cache made in
/// another checkout still looks in this one; the compile-time value is the fallback.
pub fn package_dir() -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")))
}

/// `shared/` beside the workspace, or `$BACKSEAT_SHARED`.
pub fn shared_path() -> PathBuf {
    match std::env::var_os("BACKSEAT_SHARED") {
        Some(d) => PathBuf::from(d),
        None => package_dir().join("../../shared"),
    }
}

/// `shared/` beside the workspace (or `$BACKSEAT_SHARED`), if it is there.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = shared_path();
    dir.is_dir().then_some(dir)
}

/// A fixture path, or `None` after printing why the caller skips.
pub fn fixture(rel: &str) -> Option<PathBuf> {
    match shared_dir().map(|d| d.join("fixtures").join(rel)) {
        Some(p) if p.exists() => Some(p),
        _ => {
            eprintln!("skipping: shared/fixtures/{rel} not found (set BACKSEAT_SHARED)");
            None
        }
    }
}

/// A deterministic generator for building random problems from a proptest-chosen
/// seed: the crate's own SplitMix64 behind the two draws the tests use.
pub struct Rng(SplitMix64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(SplitMix64::new(seed))
    }
    /// A whole number in `0..n` (`n > 0`).
    pub fn below(&mut self, n: u64) -> u64 {
        self.0.below(n as usize) as u64
    }
    /// A float in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        self.0.u01()
    }
}

/// Splits the box `lo..=hi` at random into `target` or fewer pieces, each with random
/// slopes and intercept; the result partitions the box.
pub fn random_partition(
    rng: &mut Rng,
    lo: Vec<u32>,
    hi: Vec<u32>,
    target: usize,
    coef: f64,
) -> Vec<Piece> {
    let mut boxes = vec![(lo, hi)];
    for _ in 0..target.saturating_sub(1) {
        let i = rng.below(boxes.len() as u64) as usize;
        let (l, h) = boxes[i].clone();
        let splittable: Vec<usize> = (0..l.len()).filter(|&d| h[d] > l[d]).collect();
        if splittable.is_empty() {
            continue;
        }
        let d = splittable[rng.below(splittable.len() as u64) as usize];
        let cut = l[d] + rng.below(u64::from(h[d] - l[d])) as u32;
        let (mut h1, mut l2) = (h.clone(), l.clone());
        h1[d] = cut;
        l2[d] = cut + 1;
        boxes[i] = (l, h1);
        boxes.push((l2, h));
    }
    boxes
        .into_iter()
        .map(|(l, h)| {
            let slopes = (0..l.len()).map(|_| (rng.unit() - 0.5) * coef).collect();
            let intercept = (rng.unit() - 0.2) * coef * 10.0;
            // A few exactly flat pieces make ties likely.
            if rng.below(5) == 0 {
                Piece::constant(l, h, intercept.round())
            } else {
                Piece::new(l, h, slopes, intercept)
            }
        })
        .collect()
}

/// A random problem: a domain of `dims` dimensions and `k` functions, some over
/// sub-domains.
pub fn random_problem(seed: u64, dims: usize, k: usize) -> (Domain, Vec<IvpFunction>) {
    let mut rng = Rng::new(seed);
    let names = ["course", "speed", "depth"];
    let mut domain = Domain::new();
    for name in names.iter().take(dims) {
        let points = 1 + rng.below(12) as u32;
        let high = if points == 1 {
            0.0
        } else {
            f64::from(points - 1) * 0.5
        };
        domain.add(name, 0.0, high, points).unwrap();
    }
    let mut functions = Vec::new();
    for _ in 0..k {
        // Each function uses a non-empty random subset of the dimensions.
        let mut used: Vec<usize> = (0..dims).filter(|_| rng.below(3) != 0).collect();
        if used.is_empty() {
            used.push(rng.below(dims as u64) as usize);
        }
        // Functions need not list their variables in the problem's order.
        if rng.below(2) == 0 {
            used.reverse();
        }
        let names: Vec<&str> = used.iter().map(|&d| domain.dim(d).name()).collect();
        let sub = domain.sub_domain(&names).unwrap();
        let lo = vec![0; sub.len()];
        let hi: Vec<u32> = sub.dims().iter().map(|d| d.max_index()).collect();
        let target = 1 + rng.below(10) as usize;
        let coef = if rng.below(4) == 0 { 200.0 } else { 10.0 };
        let pieces = random_partition(&mut rng, lo, hi, target, coef);
        let mut f = IvpFunction::new(sub, pieces).unwrap();
        // Now and then a zero weight: such a function must not change the optimum.
        f.set_pwt(if rng.below(10) == 0 {
            0.0
        } else {
            1.0 + rng.below(100) as f64
        });
        functions.push(f);
    }
    (domain, functions)
}

/// The objective `Σ wᵢ·fᵢ` at problem point `p`, with the solver's normalisation rule.
pub fn objective(domain: &Domain, functions: &[IvpFunction], p: &[u32]) -> f64 {
    functions
        .iter()
        .map(|f| {
            let fp: Vec<u32> = f
                .domain()
                .dims()
                .iter()
                .map(|d| p[domain.index(d.name()).unwrap()])
                .collect();
            let v = f.eval(&fp).expect("a partition covers every point");
            let (lo, hi) = (f.min_wt(), f.max_wt());
            let v = if hi - lo > 100.0 {
                (v - lo) * 100.0 / (hi - lo)
            } else {
                v
            };
            v * f.pwt()
        })
        .sum()
}

/// The exact optimum by enumerating every point of the domain.
pub fn brute_force(domain: &Domain, functions: &[IvpFunction]) -> f64 {
    let dim = domain.len();
    let mut p = vec![0u32; dim];
    let mut best = f64::NEG_INFINITY;
    loop {
        best = best.max(objective(domain, functions, &p));
        let mut d = dim;
        loop {
            if d == 0 {
                return best;
            }
            d -= 1;
            if p[d] < domain.dim(d).max_index() {
                p[d] += 1;
                break;
            }
            p[d] = 0;
        }
    }
}
