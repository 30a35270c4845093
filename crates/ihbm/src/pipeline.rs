//! Continuation with its branch monitor on threads of its own.
//!
//! The steps of a run ([`crate::continuation`]) depend on its corrector alone:
//! the corrector's iteration counts set the next step, the tangent's turn
//! rejects a step, the range and the norm limit end the run. The monitor's
//! test functions, the events located between two accepted points and the
//! by-products stored with a point decide nothing about the next step (for a
//! monitor that never ends a branch, [`BranchMonitor::ends_branch`]). So the
//! corrector runs ahead on the calling thread while `W` monitor threads
//! evaluate the monitor at the points already accepted: point `k` goes to
//! thread `k mod W`, which tests it, receives the tested point `k - 1` (with
//! the arclength and tests of point `k - 2`) from thread `(k - 1) mod W`,
//! passes point `k` (with those of `k - 1`) on to thread `(k + 1) mod W` and
//! locates the events between `k - 1` and `k` on a system and a
//! continuation workspace of its own (every event trial corrected onto the
//! branch, as in the sequential run). The calling thread puts the tested
//! points and their events back in order.
//!
//! What a pipelined run shares with the sequential one, and what not:
//!
//! * The same steps and accepted points: the calling thread's system sees the
//!   corrector's evaluations and the accepted points, as in the sequential
//!   run; the monitors' evaluations and the event trials' go to the monitor
//!   threads' systems. A system whose evaluations depend on the ones before
//!   only through what [`HbSystem::accept`] resets (the spur pair's contact
//!   finder forgets its certificates there) takes the sequential run's steps
//!   bit for bit; one that tracks its roots across accepted points (the
//!   generic model) may differ from it by rounding.
//! * A monitor thread's system has not seen the corrector's iterates: it
//!   finds an accepted point's roots from its previous point's certificates
//!   or from scratch, where the sequential monitor tracked them from the last
//!   iterate. A tracked root and a certified one may differ in the last ulp,
//!   and with them test values and located events.
//! * With one thread the monitor receives the sequential run's calls in the
//!   sequential order (the tests of a range-end trial that the bound
//!   replaces included), so state it carries from point to point (the warm
//!   start of refined multipliers) evolves as there. With `W` threads each
//!   monitor sees every `W`-th point and the event trials after it: its warm
//!   starts come from `W` points back, and results that depend on them (to
//!   Newton's tolerance) depend on `W`. They do not depend on the machine or
//!   the timing of the threads: who computes what, in which order, is fixed.
//!
//! `on_point` runs on the calling thread with the progress the sequential run
//! passes after the same point (the points tested so far, their events, the
//! step after the last of them), once the monitors have finished that point:
//! later than in the sequential run, with the same points and step (their
//! test values to rounding, as above), so a run resumed from it continues
//! exactly as the uninterrupted pipelined run.
//!
//! A monitor thread that panics stops the run at the next point sent to it
//! (the panic reaches the caller); a monitor that may end branches
//! ([`BranchMonitor::may_end_branch`]) is refused, as a programming error.

use crate::continuation::{
    fill_tests, leaving, stop_after, untested, Branch, BranchMonitor, BranchPoint, BranchProgress, Continuation,
    ContinuationError, ContinuationOptions, Creep, LocatedEvent, StopReason,
};
use crate::newton::max_abs;
use crate::system::HbSystem;
use std::collections::{BTreeMap, VecDeque};
use std::sync::mpsc::{channel, Receiver, Sender, TryRecvError};
use std::time::{Duration, Instant};

/// A point for a monitor thread: `keep` false for a range-end trial the
/// bound replaces (its tests are evaluated for the monitor's state, then dropped).
struct Work {
    point: BranchPoint,
    index: usize,
    keep: bool,
}

/// A tested point for the thread that locates the events after it, with the
/// arclength and tests of the point before it (for pairs of zeros within a
/// step, [`Continuation::events_in_step`]).
struct Baton {
    point: BranchPoint,
    before: Option<(f64, Vec<f64>)>,
}

/// A tested point and the events located between it and the point before.
struct Tested {
    index: usize,
    point: BranchPoint,
    events: Vec<LocatedEvent>,
}

/// Where a pipelined run starts: its progress, whether the progress's last
/// point has its tests (a resumed run) or is the untested start.
struct Seed {
    progress: BranchProgress,
    last_tested: bool,
}

/// Where a run of [`Continuation::run_monitored`] starts.
pub enum RunStart<'a> {
    /// At `(a0, lambda0)`, corrected at fixed `lambda0`, leaving in `direction`.
    At { a0: &'a [f64], lambda0: f64, direction: f64 },
    /// From a saved progress ([`Continuation::resume`]).
    Resume(BranchProgress),
}

impl Continuation {
    /// A run with the monitor `monitor` builds: on `threads` monitor threads
    /// while the corrector runs on `sys`, or, with `threads = 0`, sequentially
    /// ([`Continuation::run_observed`], [`Continuation::resume`]) on the
    /// system the monitor shares (a copy of `sys` as `monitor` made it; `sys`
    /// itself is then not used).
    pub fn run_monitored<S, S2, M2, F>(
        &mut self,
        sys: &mut S,
        monitor: &F,
        threads: usize,
        start: RunStart<'_>,
        on_point: impl FnMut(&BranchProgress),
    ) -> Result<Branch, ContinuationError>
    where
        S: HbSystem + ?Sized,
        S2: HbSystem,
        M2: BranchMonitor,
        F: Fn() -> (S2, M2) + Sync,
    {
        if threads == 0 {
            let (mut shared, mut mon) = monitor();
            return match start {
                RunStart::At { a0, lambda0, direction } => {
                    self.run_observed(&mut shared, &mut mon, a0, lambda0, direction, on_point)
                }
                RunStart::Resume(progress) => self.resume(&mut shared, &mut mon, progress, on_point),
            };
        }
        match start {
            RunStart::At { a0, lambda0, direction } => {
                self.run_pipelined(sys, monitor, threads, a0, lambda0, direction, on_point)
            }
            RunStart::Resume(progress) => self.resume_pipelined(sys, monitor, threads, progress, on_point),
        }
    }

    /// [`Continuation::run_observed`] with the monitor on `threads` threads of
    /// its own (module docs; at least one). `monitor` builds, on each of them,
    /// a monitor and the system its event trials are corrected on (normally a
    /// clone of `sys` fresh from its constructor, which the monitor may share).
    #[allow(clippy::too_many_arguments)]
    pub fn run_pipelined<S, S2, M2, F>(
        &mut self,
        sys: &mut S,
        monitor: F,
        threads: usize,
        a0: &[f64],
        lambda0: f64,
        direction: f64,
        on_point: impl FnMut(&BranchProgress),
    ) -> Result<Branch, ContinuationError>
    where
        S: HbSystem + ?Sized,
        S2: HbSystem,
        M2: BranchMonitor,
        F: Fn() -> (S2, M2) + Sync,
    {
        let y = self.start_point(sys, a0, lambda0)?;
        let progress = self.untested_start(sys, y, &leaving(self.n(), direction))?;
        self.pipeline(sys, &monitor, threads, Seed { progress, last_tested: false }, on_point)
    }

    /// [`Continuation::resume`] with the monitor on `threads` threads of its own.
    pub fn resume_pipelined<S, S2, M2, F>(
        &mut self,
        sys: &mut S,
        monitor: F,
        threads: usize,
        progress: BranchProgress,
        on_point: impl FnMut(&BranchProgress),
    ) -> Result<Branch, ContinuationError>
    where
        S: HbSystem + ?Sized,
        S2: HbSystem,
        M2: BranchMonitor,
        F: Fn() -> (S2, M2) + Sync,
    {
        let tests_len = {
            let (_, mon) = monitor();
            mon.count() + mon.payload()
        };
        self.resume_point(sys, &progress, tests_len)?;
        self.pipeline(sys, &monitor, threads, Seed { progress, last_tested: true }, on_point)
    }

    /// The stepping loop of [`Continuation::run_pipelined`] from `seed`.
    fn pipeline<S, S2, M2, F>(
        &mut self,
        sys: &mut S,
        monitor: &F,
        threads: usize,
        seed: Seed,
        on_point: impl FnMut(&BranchProgress),
    ) -> Result<Branch, ContinuationError>
    where
        S: HbSystem + ?Sized,
        S2: HbSystem,
        M2: BranchMonitor,
        F: Fn() -> (S2, M2) + Sync,
    {
        let threads = threads.max(1);
        let Seed { progress: BranchProgress { mut points, events, ds }, last_tested } = seed;
        let mut last = points.last().expect("a progress has its start").clone();
        // the untested start goes to the first monitor; a resumed run's last point is the next point's predecessor
        let start = if last_tested { None } else { points.pop() };
        let count = points.len() + usize::from(start.is_some());
        let creep = Creep::after(&self.opts, &points);
        let (opts, n) = (self.opts, self.n());
        std::thread::scope(|scope| {
            let (done_tx, done) = channel();
            let (mut work, mut batons) = (Vec::new(), Vec::new());
            let mut receivers = Vec::new();
            for _ in 0..threads {
                let (w, wr) = channel::<Work>();
                let (b, br) = channel::<Baton>();
                work.push(w);
                batons.push(b);
                receivers.push((wr, br));
            }
            if last_tested {
                let before = points.len().checked_sub(2).map(|i| (points[i].s, points[i].tests.clone()));
                let _ = batons[count % threads].send(Baton { point: last.clone(), before });
            }
            let mut workers = Vec::new();
            let first = start.is_some().then_some(0);
            for (j, (wr, br)) in receivers.into_iter().enumerate() {
                let lane = Lane { work: wr, baton: br, next: batons[(j + 1) % threads].clone(), done: done_tx.clone() };
                let spawned = std::thread::Builder::new()
                    .name(format!("branch-monitor-{j}"))
                    .spawn_scoped(scope, move || monitor_thread(monitor, opts, n, first, lane));
                workers.push(
                    spawned.map_err(|e| ContinuationError::Options(format!("cannot start a monitor thread: {e}")))?,
                );
            }
            drop((batons, done_tx));
            if let Some(point) = start {
                let _ = work[0].send(Work { point, index: 0, keep: true });
            }
            let mut collector = Collector { points, events, pending: BTreeMap::new(), due: VecDeque::new(), on_point };
            let before = if last_tested {
                collector.points.len().checked_sub(2).map(|i| collector.points[i].clone())
            } else {
                None
            };
            let stop = self.step_ahead(sys, (before, &mut last), (count, creep), ds, &work, &done, &mut collector);
            drop(work);
            for tested in done.iter() {
                collector.take(tested);
            }
            for worker in workers {
                if let Err(panic) = worker.join() {
                    std::panic::resume_unwind(panic);
                }
            }
            let Collector { points, mut events, .. } = collector;
            events.sort_by(|a, b| a.point.s.total_cmp(&b.point.s));
            Ok(Branch { points, events, stop })
        })
    }

    /// The corrector's side: accepted points after `last` (the run's point
    /// `count - 1`; `creep` counts the creeping steps up to it) to the
    /// monitor threads (point `k` to thread `k mod W`) until the run stops,
    /// tested points from `done` to the collector meanwhile.
    #[allow(clippy::too_many_arguments)]
    fn step_ahead<S: HbSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        (mut before, last): (Option<BranchPoint>, &mut BranchPoint),
        (mut count, mut creep): (usize, Creep),
        mut ds: f64,
        work: &[Sender<Work>],
        done: &Receiver<Tested>,
        collector: &mut Collector<impl FnMut(&BranchProgress)>,
    ) -> StopReason {
        let o = self.opts;
        // a failed send means that monitor thread panicked: the run stops, its join reports it
        let send = |point: BranchPoint, index: usize, keep: bool| {
            work[index % work.len()].send(Work { point, index, keep }).is_ok()
        };
        loop {
            if count >= o.max_points {
                return StopReason::PointLimit;
            }
            let Some((yn, tn, iters)) = self.next_point(sys, before.as_ref(), last, &mut ds) else {
                return StopReason::StepBelowMinimum;
            };
            let mut pt = untested(&yn, tn, last.s + ds, iters);
            let out_of_range = self.out_of_range(pt.lambda);
            if out_of_range {
                if let Some((yb, tb, sb)) = self.onto_bound(sys, last, &yn, ds) {
                    if !send(std::mem::replace(&mut pt, untested(&yb, tb, sb, 0)), count, false) {
                        return StopReason::PointLimit;
                    }
                }
            }
            let too_large = max_abs(&pt.a) > o.max_norm;
            let stalled = creep.step(pt.s - last.s);
            sys.accept(&pt.a, pt.lambda);
            if !send(pt.clone(), count, true) {
                return StopReason::PointLimit;
            }
            before = Some(std::mem::replace(last, pt));
            count += 1;
            if let Some(reason) = stop_after(out_of_range, false, too_large, stalled) {
                return reason;
            }
            ds = self.next_step(ds, iters);
            collector.due.push_back((count - 1, ds));
            while let Ok(tested) = done.try_recv() {
                collector.take(tested);
            }
        }
    }
}

/// The tested points and events in order on the calling thread, and the
/// `on_point` calls due for them.
struct Collector<F> {
    points: Vec<BranchPoint>,
    events: Vec<LocatedEvent>,
    /// Tested points that arrived before one of their predecessors.
    pending: BTreeMap<usize, Tested>,
    /// Point index and the step after it, for each point after which the
    /// sequential run calls `on_point`.
    due: VecDeque<(usize, f64)>,
    on_point: F,
}

impl<F: FnMut(&BranchProgress)> Collector<F> {
    fn take(&mut self, tested: Tested) {
        self.pending.insert(tested.index, tested);
        while let Some(next) = self.pending.remove(&self.points.len()) {
            self.points.push(next.point);
            self.events.extend(next.events);
            self.report(self.points.len() - 1);
        }
    }

    fn report(&mut self, index: usize) {
        while let Some(&(i, ds)) = self.due.front() {
            if i > index {
                break;
            }
            self.due.pop_front();
            if i == index {
                let progress = BranchProgress {
                    points: std::mem::take(&mut self.points),
                    events: std::mem::take(&mut self.events),
                    ds,
                };
                (self.on_point)(&progress);
                (self.points, self.events) = (progress.points, progress.events);
            }
        }
    }
}

/// One monitor thread's channels: its points, its points' predecessors (the
/// tested point before each, from the thread that tested it), the thread
/// after it, the results.
struct Lane {
    work: Receiver<Work>,
    baton: Receiver<Baton>,
    next: Sender<Baton>,
    done: Sender<Tested>,
}

/// The monitor's side: tests of every point from `work` in order, the events
/// between each kept point and its predecessor, results to `done`. Point
/// `first` (the untested start) has no predecessor.
fn monitor_thread<S2: HbSystem, M2: BranchMonitor>(
    build: &impl Fn() -> (S2, M2),
    opts: ContinuationOptions,
    n: usize,
    first: Option<usize>,
    lane: Lane,
) {
    let (mut sys, mut mon) = build();
    assert!(!mon.may_end_branch(), "a monitor that ends branches needs the sequential run");
    let mut ws = Continuation::new(n, opts);
    while let Some(Work { mut point, index, keep }) = poll(&lane.work) {
        fill_tests(&mut mon, &mut point);
        if !keep {
            continue;
        }
        let prev = if first == Some(index) {
            None
        } else {
            let Some(prev) = poll(&lane.baton) else { return };
            Some(prev)
        };
        // the next thread's event trials need this point's tests and its predecessor's, not its events
        let before = prev.as_ref().map(|p| (p.point.s, p.point.tests.clone()));
        let _ = lane.next.send(Baton { point: point.clone(), before });
        let events = match prev.as_ref() {
            Some(Baton { point: p, before }) => {
                let before = before.as_ref().map(|(s, tests)| (*s, tests.as_slice()));
                ws.events_in_step(&mut sys, &mut mon, before, p, &point, index - 1)
            }
            None => Vec::new(),
        };
        sys.accept(&point.a, point.lambda);
        if lane.done.send(Tested { index, point, events }).is_err() {
            return;
        }
    }
}

/// The next item from `rx`: polled for a while (a point arrives every few
/// tens of microseconds, and waking a parked thread costs the sender a
/// system call per point), first busily, then yielding the core to any other
/// thread that wants it (the corrector, where monitor threads outnumber the
/// free cores), then waited for. `None` once the sender is gone.
fn poll<T>(rx: &Receiver<T>) -> Option<T> {
    let start = Instant::now();
    loop {
        match rx.try_recv() {
            Ok(item) => return Some(item),
            Err(TryRecvError::Disconnected) => return None,
            Err(TryRecvError::Empty) => {
                let waited = start.elapsed();
                if waited < SPIN {
                    std::hint::spin_loop();
                } else if waited < YIELD {
                    std::thread::yield_now();
                } else {
                    return rx.recv().ok();
                }
            }
        }
    }
}

/// How long a monitor thread polls busily for its next item, and how long
/// it polls in all before it blocks.
const SPIN: Duration = Duration::from_micros(20);
const YIELD: Duration = Duration::from_micros(300);
