//! The warm-start cache of steady states (moka), shared by every request of a server.
//!
//! Solutions are keyed by their *family* — the validated model, the solver options and the
//! method, i.e. everything but the speed — plus the speed and whether stability was asked for.
//! - An exact repeat (same family, speed and stability flag) is answered from the cache, with
//!   `warm_start: "cache"`; no solve runs.
//! - Otherwise, when the family has a converged solution within `warm_window` (relative) of the
//!   requested speed, Newton starts from the nearest one (MODEL.md §5: a neighbouring steady
//!   state is the best guess continuation has). The response says `warm_start: "cache"` when
//!   that guess was used (`Route::Guess`); when Newton fails from it the engine falls back to a
//!   cold start by itself and the response says `"none"`.
//! - A request with its own `initial_guess` bypasses the cache (it chose its start).
//!
//! The cache is bounded by an estimate of the bytes it holds (a weigher) and entries leave after
//! `time_to_idle` without a read. Hits, misses, warm starts and fallbacks are counted
//! ([`SolveCache::stats`]); the server exports them in `/metrics`.
//!
//! Coexisting branches (MODEL.md §5: near a fold both a low and a high orbit exist) make the
//! answer depend on the start: a warm start follows the branch of its neighbour, as a sweep
//! would, where a cold start takes the static-equilibrium route.

use crate::api::{SolveRequest, SolveResponse};
use crate::engine::solve::{self, Guess, Route, SolveSpec};
use crate::engine::Result;
use moka::notification::RemovalCause;
use std::collections::{BTreeSet, HashMap};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

/// Cache settings.
#[derive(Debug, Clone, PartialEq)]
pub struct CacheConfig {
    /// Off: every request is solved cold (or from its own guess).
    pub enabled: bool,
    /// Bound on the estimated bytes held.
    pub max_bytes: u64,
    /// An entry not read for this long is dropped.
    pub time_to_idle: Duration,
    /// A cached solution at `s0` warm-starts a request at `s` when `|s − s0| ≤ window·s`.
    pub warm_window: f64,
}

impl Default for CacheConfig {
    fn default() -> Self {
        CacheConfig {
            enabled: true,
            max_bytes: 64 << 20,
            time_to_idle: Duration::from_secs(600),
            warm_window: 0.05,
        }
    }
}

/// Everything but the speed: the canonical text of the validated model, options and method.
/// (`{:?}` of `f64` is exact and round-trips, so equal text means equal inputs.)
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Family(Arc<str>);

impl Family {
    /// The family of a spec.
    pub fn of(spec: &SolveSpec) -> Family {
        Family(format!("{:?}|{:?}|{:?}", spec.model, spec.options, spec.method).into())
    }
}

/// The exact key of one cached response.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct CacheKey {
    family: Family,
    /// `speed_rpm.to_bits()`: speeds are finite and positive, so the bits sort as the values.
    speed_bits: u64,
    stability: bool,
}

impl CacheKey {
    /// The key of a spec.
    pub fn of(spec: &SolveSpec) -> CacheKey {
        CacheKey {
            family: Family::of(spec),
            speed_bits: spec.speed_rpm.to_bits(),
            stability: spec.stability,
        }
    }
}

/// How a response was produced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// An exact repeat, answered from the cache.
    Hit,
    /// Solved with Newton starting from a cached neighbour.
    WarmStart,
    /// Solved cold (nothing near was cached, or Newton failed from the neighbour).
    Cold,
    /// Not looked up: the cache is off or the request brought its own guess.
    Bypass,
}

impl Outcome {
    /// Lower-case name (for logs and metrics labels).
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Hit => "hit",
            Outcome::WarmStart => "warm_start",
            Outcome::Cold => "cold",
            Outcome::Bypass => "bypass",
        }
    }
}

/// The result of [`SolveCache::lookup`]. (Returned once per request and matched at once, so
/// the size of its variants does not matter.)
#[derive(Debug)]
#[allow(clippy::large_enum_variant)]
pub enum Lookup {
    /// An exact repeat: the cached response with `warm_start: "cache"`.
    Hit(SolveResponse),
    /// A solve to run (CPU work: hand it to [`SolveCache::solve_pending`] off the async runtime).
    Solve(Pending),
}

/// A validated solve that the cache could not answer.
#[derive(Debug)]
pub struct Pending {
    spec: SolveSpec,
    start: Start,
}

impl Pending {
    /// What will be solved.
    pub fn spec(&self) -> &SolveSpec {
        &self.spec
    }
}

#[derive(Debug)]
enum Start {
    /// Look for a cached neighbour, store the result.
    Cached(CacheKey),
    /// The request's own guess (HB layout, harmonics).
    Request(Vec<f64>, usize),
    /// The cache is off.
    Cold,
}

/// Counters and sizes of the cache.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CacheStats {
    /// Exact repeats answered.
    pub hits: u64,
    /// Lookups that found no exact repeat.
    pub misses: u64,
    /// Solves that converged from a cached neighbour.
    pub warm_starts: u64,
    /// Solves where Newton failed from the neighbour and the engine went cold.
    pub warm_start_fallbacks: u64,
    /// Entries held.
    pub entries: u64,
    /// Estimated bytes held.
    pub bytes: u64,
}

type Index = Arc<Mutex<HashMap<Family, BTreeSet<(u64, bool)>>>>;

/// A cached answer with its orbit's speed slope ([`solve::Solution::speed_slope`]), the
/// first-order predictor a neighbouring speed's warm start begins from.
struct Entry {
    resp: SolveResponse,
    slope: Option<Vec<f64>>,
}

/// The cache. Cheap to share behind an `Arc`; every method takes `&self`.
pub struct SolveCache {
    config: CacheConfig,
    entries: moka::sync::Cache<CacheKey, Arc<Entry>>,
    /// Speeds cached per family, for the nearest-neighbour search (kept in step by the
    /// eviction listener; a stale speed is skipped at lookup).
    index: Index,
    hits: AtomicU64,
    misses: AtomicU64,
    warm_starts: AtomicU64,
    warm_start_fallbacks: AtomicU64,
}

impl std::fmt::Debug for SolveCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SolveCache")
            .field("config", &self.config)
            .field("stats", &self.stats())
            .finish()
    }
}

/// Estimated bytes of one entry: the response's vectors and strings plus fixed overhead.
fn weight(key: &CacheKey, e: &Entry) -> u32 {
    let r = &e.resp;
    let floats = 2 * (1 + r.coefficients.x.cos.len() + r.coefficients.x.sin.len())
        + r.stability.as_ref().map_or(0, |s| 2 * s.multipliers.len())
        + e.slope.as_ref().map_or(0, Vec::len);
    let strings = r.termination.len()
        + r.method.len()
        + r.route.len()
        + r.warm_start.len()
        + r.frequencies.cage_ratio_form.len();
    let bytes = std::mem::size_of::<Entry>()
        + std::mem::size_of::<CacheKey>()
        + 8 * floats
        + strings
        + key.family.0.len()
        + 64;
    u32::try_from(bytes).unwrap_or(u32::MAX)
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl SolveCache {
    /// An empty cache.
    pub fn new(config: CacheConfig) -> SolveCache {
        let index: Index = Arc::default();
        let listener_index = index.clone();
        let entries = moka::sync::Cache::builder()
            .max_capacity(config.max_bytes)
            .weigher(|k: &CacheKey, v: &Arc<Entry>| weight(k, v))
            .time_to_idle(config.time_to_idle)
            .eviction_listener(move |k: Arc<CacheKey>, _v, cause| {
                if cause == RemovalCause::Replaced {
                    return;
                }
                let mut idx = lock(&listener_index);
                if let Some(set) = idx.get_mut(&k.family) {
                    set.remove(&(k.speed_bits, k.stability));
                    if set.is_empty() {
                        idx.remove(&k.family);
                    }
                }
            })
            .build();
        SolveCache {
            config,
            entries,
            index,
            hits: AtomicU64::new(0),
            misses: AtomicU64::new(0),
            warm_starts: AtomicU64::new(0),
            warm_start_fallbacks: AtomicU64::new(0),
        }
    }

    /// The settings.
    pub fn config(&self) -> &CacheConfig {
        &self.config
    }

    /// Validates `req` and answers an exact repeat from the cache (cheap: no solve runs).
    pub fn lookup(&self, req: &SolveRequest) -> Result<Lookup> {
        let spec = super::solve_spec(req)?;
        let start = if let Some(g) = &req.initial_guess {
            let k = g.harmonics("initial_guess")?;
            Start::Request(g.to_vector(), k)
        } else if self.config.enabled {
            let key = CacheKey::of(&spec);
            if let Some(hit) = self.entries.get(&key) {
                self.hits.fetch_add(1, Ordering::Relaxed);
                let mut r = hit.resp.clone();
                r.warm_start = "cache".into();
                return Ok(Lookup::Hit(r));
            }
            self.misses.fetch_add(1, Ordering::Relaxed);
            Start::Cached(key)
        } else {
            Start::Cold
        };
        Ok(Lookup::Solve(Pending { spec, start }))
    }

    /// Solves a pending request (the CPU part): from the nearest cached neighbour when there
    /// is one, and stores a converged result.
    pub fn solve_pending(&self, p: Pending) -> Result<(SolveResponse, Outcome)> {
        let spec = &p.spec;
        match p.start {
            Start::Request(z, k) => {
                let g = Guess {
                    coefficients: &z,
                    harmonics: k,
                    slope: None,
                };
                let s = solve::solve(spec, Some(g))?;
                let warm = if s.route == Route::Guess {
                    "request"
                } else {
                    "none"
                };
                Ok((super::solve_response(spec, &s, warm), Outcome::Bypass))
            }
            Start::Cold => {
                let s = solve::solve(spec, None)?;
                Ok((super::solve_response(spec, &s, "none"), Outcome::Bypass))
            }
            Start::Cached(key) => {
                let (resp, outcome, slope) = match self.nearest(&key, spec.speed_rpm) {
                    Some(n) => {
                        let z = n.resp.coefficients.to_vector();
                        let g = Guess {
                            coefficients: &z,
                            harmonics: n.resp.harmonics,
                            slope: n.slope.as_deref().map(|d| (d, n.resp.speed_rpm)),
                        };
                        let s = solve::solve(spec, Some(g))?;
                        if s.route == Route::Guess {
                            self.warm_starts.fetch_add(1, Ordering::Relaxed);
                            let r = super::solve_response(spec, &s, "cache");
                            (r, Outcome::WarmStart, s.speed_slope)
                        } else {
                            self.warm_start_fallbacks.fetch_add(1, Ordering::Relaxed);
                            let r = super::solve_response(spec, &s, "none");
                            (r, Outcome::Cold, s.speed_slope)
                        }
                    }
                    None => {
                        let s = solve::solve(spec, None)?;
                        let r = super::solve_response(spec, &s, "none");
                        (r, Outcome::Cold, s.speed_slope)
                    }
                };
                if resp.converged {
                    self.insert(key, resp.clone(), slope);
                }
                Ok((resp, outcome))
            }
        }
    }

    /// [`lookup`](Self::lookup) then, on a miss, [`solve_pending`](Self::solve_pending): the
    /// whole cached solve on the calling thread.
    pub fn solve(&self, req: &SolveRequest) -> Result<(SolveResponse, Outcome)> {
        match self.lookup(req)? {
            Lookup::Hit(r) => Ok((r, Outcome::Hit)),
            Lookup::Solve(p) => self.solve_pending(p),
        }
    }

    fn insert(&self, key: CacheKey, resp: SolveResponse, slope: Option<Vec<f64>>) {
        lock(&self.index)
            .entry(key.family.clone())
            .or_default()
            .insert((key.speed_bits, key.stability));
        self.entries.insert(key, Arc::new(Entry { resp, slope }));
    }

    /// The cached converged solution of `key`'s family nearest to `rpm`, within the window:
    /// walks outwards from `rpm` in the family's sorted speeds (O(log n) for the first step),
    /// skipping speeds whose entry has left the cache.
    fn nearest(&self, key: &CacheKey, rpm: f64) -> Option<Arc<Entry>> {
        let w = self.config.warm_window * rpm;
        if w.is_nan() || w <= 0.0 {
            return None;
        }
        let (lo, hi) = ((rpm - w).max(0.0), rpm + w);
        let here = rpm.to_bits();
        // A few candidates each side, nearest first (more than one only when entries expired).
        const PER_SIDE: usize = 4;
        let mut candidates: Vec<(f64, u64, bool)> = {
            let idx = lock(&self.index);
            let set = idx.get(&key.family)?;
            let below = set
                .range(..(here, false))
                .rev()
                .take_while(|(b, _)| f64::from_bits(*b) >= lo)
                .take(PER_SIDE);
            let above = set
                .range((here, false)..)
                .take_while(|(b, _)| f64::from_bits(*b) <= hi)
                .take(PER_SIDE);
            below
                .chain(above)
                .map(|&(bits, st)| ((f64::from_bits(bits) - rpm).abs(), bits, st))
                .collect()
        };
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        candidates.into_iter().find_map(|(_, bits, st)| {
            self.entries.get(&CacheKey {
                family: key.family.clone(),
                speed_bits: bits,
                stability: st,
            })
        })
    }

    /// Counters and sizes (runs moka's pending maintenance first so the sizes are current).
    pub fn stats(&self) -> CacheStats {
        self.entries.run_pending_tasks();
        CacheStats {
            hits: self.hits.load(Ordering::Relaxed),
            misses: self.misses.load(Ordering::Relaxed),
            warm_starts: self.warm_starts.load(Ordering::Relaxed),
            warm_start_fallbacks: self.warm_start_fallbacks.load(Ordering::Relaxed),
            entries: self.entries.entry_count(),
            bytes: self.entries.weighted_size(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn req(rpm: f64) -> SolveRequest {
        SolveRequest {
            speed_rpm: Some(rpm),
            ..SolveRequest::default()
        }
    }

    #[test]
    fn exact_repeat_is_a_hit_and_a_neighbour_warm_starts() {
        let c = SolveCache::new(CacheConfig::default());
        let (a, o) = c.solve(&req(4055.0)).unwrap();
        assert_eq!((o, a.warm_start.as_str()), (Outcome::Cold, "none"));
        let (b, o) = c.solve(&req(4055.0)).unwrap();
        assert_eq!((o, b.warm_start.as_str()), (Outcome::Hit, "cache"));
        assert_eq!(b.coefficients, a.coefficients);
        let (n, o) = c.solve(&req(4100.0)).unwrap();
        assert_eq!((o, n.warm_start.as_str()), (Outcome::WarmStart, "cache"));
        assert_eq!(n.route, "guess");
        assert!(n.converged);
        // Outside the 5 % window: cold.
        let (_, o) = c.solve(&req(6000.0)).unwrap();
        assert_eq!(o, Outcome::Cold);
        let st = c.stats();
        assert_eq!((st.hits, st.misses, st.warm_starts), (1, 3, 1));
        assert_eq!(st.entries, 3);
        assert!(st.bytes > 0);
    }

    #[test]
    fn stability_flag_is_part_of_the_exact_key() {
        let c = SolveCache::new(CacheConfig::default());
        c.solve(&req(4055.0)).unwrap();
        let mut r = req(4055.0);
        r.stability = Some(true);
        let (s, o) = c.solve(&r).unwrap();
        assert_eq!(o, Outcome::WarmStart);
        assert!(s.stability.is_some());
    }

    /// The family is the whole model: unbalance, every defect's race, ball and spin phase, and
    /// the defect list all tell models apart (MODEL.md §11).
    #[test]
    fn the_family_keys_on_every_model_field() {
        use crate::engine::model::{Defect, Race};
        let family = |m: &crate::engine::Model| Family::of(&SolveSpec::new(m.clone(), 4055.0));
        let base = crate::engine::Model::study_defective();
        let mut variants = vec![base.clone()];
        let mut m = base.clone();
        m.rotor.unbalance_kg_m = 2.6e-4;
        variants.push(m.clone());
        m.rotor.unbalance_phase_rad = 0.5;
        variants.push(m);
        for race in [Race::Inner, Race::Ball] {
            let mut m = base.clone();
            m.defect.as_mut().unwrap().race = race;
            variants.push(m);
        }
        let mut m = base.clone();
        m.defect = Some(Defect {
            race: Race::Ball,
            ball: 2,
            ..Defect::default()
        });
        variants.push(m.clone());
        m.defect.as_mut().unwrap().spin_phase_rad = 0.1;
        variants.push(m);
        let mut m = base.clone();
        m.defects.push(Defect::default());
        variants.push(m);
        let fams: std::collections::HashSet<_> = variants.iter().map(family).collect();
        assert_eq!(fams.len(), variants.len());
    }

    #[test]
    fn disabled_cache_never_answers() {
        let c = SolveCache::new(CacheConfig {
            enabled: false,
            ..CacheConfig::default()
        });
        c.solve(&req(4055.0)).unwrap();
        let (r, o) = c.solve(&req(4055.0)).unwrap();
        assert_eq!((o, r.warm_start.as_str()), (Outcome::Bypass, "none"));
        assert_eq!(c.stats(), CacheStats::default());
    }
}
