//! Cost of one pose evaluation of the anchor search, with an SVD-based evaluation as the baseline
//! in the same run.
//!
//! Run: `cargo bench --bench ptm_design`. Groups:
//! - `ptm_design_eval/lu_1norm`: one pose of the search kernel: lengths and stroke, the 24 distances
//!   (unpruned), the scaled Jacobian and its 1-norm condition number by the specialized 6 × 6 LU.
//! - `ptm_design_eval/svd_2norm_baseline`: the same pose with the condition number by nalgebra's SVD.
//! - `ptm_design_cond/lu_1norm`, `ptm_design_cond/nalgebra_inverse_1norm`,
//!   `ptm_design_cond/svd_2norm`: the condition number alone, from the same matrices.
//! - `ptm_design_search/candidate_27195_poses`: the Table I layout over the S1 set at 2 mm / 2.5°
//!   (555 positions × 49 tilts = 27,195 poses; screening, pruned distances, early exits): the time
//!   per pose evaluation is this median / 27,195.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing,
    missing_docs
)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use endoctl::host::ptm_design::evaluate::{condition_number_1, condition_number_2_svd, to_rows};
use endoctl::host::ptm_design::{
    Candidate, ConditionMeasure, CosineSign, DesignModel, Handpiece, Placement, PoseSet,
    PoseSetSpec, SearchConfig, evaluate_candidate,
};
use endoctl::nalgebra::Isometry3;
use endoctl::ptm::{Geometry, kinematics};

fn poses() -> (PoseSet, Vec<Isometry3<f64>>) {
    let set = PoseSet::new(PoseSetSpec::s1(2.0, 2.5), Placement::table_i()).unwrap();
    let mut v = Vec::new();
    for t in 0..set.tilts().len() {
        for p in (0..set.positions().len()).step_by(3) {
            v.push(set.pose(t, p).unwrap());
        }
    }
    (set, v)
}

fn eval(c: &mut Criterion) {
    let g = Geometry::<f64>::posterior();
    let (set, list) = poses();
    let model =
        DesignModel::new(&g, &Handpiece::table_i_default(), &set.registered_pose()).unwrap();
    let mut k = 0usize;
    c.bench_function("ptm_design_eval/lu_1norm", |b| {
        b.iter(|| {
            k = (k + 1) % list.len();
            black_box(model.evaluate_pose(black_box(&list[k]), ConditionMeasure::OneNorm))
        })
    });
    c.bench_function("ptm_design_eval/svd_2norm_baseline", |b| {
        b.iter(|| {
            k = (k + 1) % list.len();
            black_box(model.evaluate_pose(black_box(&list[k]), ConditionMeasure::TwoNormSvd))
        })
    });

    let mats: Vec<[[f64; 6]; 6]> = list
        .iter()
        .map(|p| {
            let mut j = kinematics::jacobian(&g, p);
            for mut col in j.fixed_columns_mut::<3>(3).column_iter_mut() {
                col /= g.lever();
            }
            to_rows(&j)
        })
        .collect();
    let nmats: Vec<_> = list.iter().map(|p| kinematics::jacobian(&g, p)).collect();
    c.bench_function("ptm_design_cond/lu_1norm", |b| {
        b.iter(|| {
            k = (k + 1) % mats.len();
            black_box(condition_number_1(black_box(&mats[k])))
        })
    });
    c.bench_function("ptm_design_cond/nalgebra_inverse_1norm", |b| {
        b.iter(|| {
            k = (k + 1) % nmats.len();
            let j = black_box(&nmats[k]);
            let inv = j.try_inverse().unwrap();
            black_box(kinematics::condition_number_1(&g, j, &inv))
        })
    });
    c.bench_function("ptm_design_cond/svd_2norm", |b| {
        b.iter(|| {
            k = (k + 1) % mats.len();
            black_box(condition_number_2_svd(black_box(&mats[k])))
        })
    });
}

fn candidate(c: &mut Criterion) {
    let set = PoseSet::new(PoseSetSpec::s1(2.0, 2.5), Placement::table_i()).unwrap();
    assert_eq!(set.len(), 27_195);
    let cand = Candidate::new(19.0, [1.15, 1.23, 2.67], CosineSign::TableI);
    let cfg = SearchConfig::default();
    let n = set.len();
    let r = evaluate_candidate(&cand, &set, &cfg).unwrap();
    assert!(r.loss().is_some(), "{r:?}");
    let mut g = c.benchmark_group("ptm_design_search");
    g.sample_size(10);
    g.bench_function("candidate_27195_poses", |b| {
        b.iter(|| black_box(evaluate_candidate(black_box(&cand), &set, &cfg).unwrap()))
    });
    g.finish();
    eprintln!(
        "ptm_design_search/candidate_27195_poses: {n} poses, {} evaluations per iteration",
        r.evaluations
    );
}

criterion_group!(benches, eval, candidate);
criterion_main!(benches);
