//! The library's orchestration (`slipsense::pipeline`): parallel fits report through the
//! `Reporter` (one stage, one fit handle per job, every step counted) and give, in job order,
//! exactly the results of running each job alone.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use slipsense::eval::protocol::{run_job, table2_jobs};
use slipsense::learn::model::{Hyperparameters, RegressorKind};
use slipsense::learn::Progress;
use slipsense::pipeline::{self, Reporter, Stage};

mod fixture_support;
use fixture_support::samples;

/// Counts what a reporter is told.
#[derive(Default)]
struct Counting {
    stages: Mutex<Vec<(String, u64)>>,
    incs: AtomicU64,
    fits: Mutex<Vec<String>>,
    updates: AtomicU64,
    last_done: Mutex<Vec<(u64, u64)>>,
}

struct Handle<'a>(&'a Counting);

impl Reporter for Counting {
    fn stage(&self, name: &str, total: u64) -> Box<dyn Stage + '_> {
        self.stages.lock().unwrap().push((name.to_string(), total));
        Box::new(Handle(self))
    }
}

impl Stage for Handle<'_> {
    fn inc(&self) {
        self.0.incs.fetch_add(1, Ordering::SeqCst);
    }
    fn fit(&self, label: &str) -> Box<dyn Progress + '_> {
        self.0.fits.lock().unwrap().push(label.to_string());
        Box::new(Handle(self.0))
    }
}

impl Progress for Handle<'_> {
    fn update(&self, done: u64, total: u64) {
        self.0.updates.fetch_add(1, Ordering::SeqCst);
        self.0.last_done.lock().unwrap().push((done, total));
    }
}

#[test]
fn run_jobs_reports_one_stage_and_one_fit_per_job_and_matches_each_job_alone() {
    let set = samples();
    // The forests of data set 1 (paper hyperparameters: 50 trees, fast on 400 rows).
    let jobs: Vec<_> = table2_jobs(&set, 7)
        .unwrap()
        .into_iter()
        .filter(|j| j.regressor == RegressorKind::Rf && j.dataset == 1)
        .collect();
    assert!(!jobs.is_empty());
    let seen = Counting::default();
    let results = pipeline::run_jobs(&set, &jobs, "table2", &seen).unwrap();
    assert_eq!(*seen.stages.lock().unwrap(), vec![("table2".to_string(), jobs.len() as u64)]);
    assert_eq!(seen.incs.load(Ordering::SeqCst), jobs.len() as u64);
    let mut labels = seen.fits.lock().unwrap().clone();
    labels.sort();
    let mut want: Vec<String> = jobs.iter().map(|j| j.label()).collect();
    want.sort();
    assert_eq!(labels, want);
    // Each forest reports its trees, up to all 50.
    assert!(seen.updates.load(Ordering::SeqCst) >= jobs.len() as u64);
    assert!(seen.last_done.lock().unwrap().iter().any(|&(d, t)| d == t && t == 50));
    // Results in job order, equal to each job run alone (silently).
    for (job, r) in jobs.iter().zip(&results) {
        assert_eq!(r.job, *job);
        let alone = run_job(&set, job, &Hyperparameters::paper(job.regressor)).unwrap();
        assert_eq!(r.y_pred, alone.y_pred, "{}", job.label());
    }
    let quiet = pipeline::run_jobs(&set, &jobs, "table2", &pipeline::Silent).unwrap();
    assert_eq!(
        quiet.iter().map(|r| &r.y_pred).collect::<Vec<_>>(),
        results.iter().map(|r| &r.y_pred).collect::<Vec<_>>()
    );
}
