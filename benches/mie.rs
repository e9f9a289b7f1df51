//! Criterion benchmarks of the Lorenz-Mie kernels (the same workloads as
//! `microscatter bench mie`, see BENCHMARKS.md). Run with `cargo bench --bench mie`.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use microscatter::mie::{Amplitudes, MieSolver};
use num_complex::Complex64;

fn efficiencies(c: &mut Criterion) {
    let m = Complex64::new(1.5, 0.01);
    let mut solver = MieSolver::new();
    let mut group = c.benchmark_group("mie_efficiencies");
    for x in [10.0, 1e3, 1e5] {
        group.bench_with_input(BenchmarkId::from_parameter(x), &x, |b, &x| {
            b.iter(|| {
                black_box(
                    solver
                        .solve(black_box(m), black_box(x))
                        .unwrap()
                        .efficiencies(),
                )
            })
        });
    }
    group.finish();
}

fn amplitudes(c: &mut Criterion) {
    let m = Complex64::new(1.5, 0.01);
    let mut solver = MieSolver::new();
    let mu: Vec<f64> = (0..1000).map(|i| -1.0 + 2.0 * i as f64 / 999.0).collect();
    let mut out = vec![Amplitudes::default(); mu.len()];
    c.bench_function("mie_s1_s2_1000_angles_x1e3", |b| {
        b.iter(|| {
            let series = solver.solve(m, 1e3).unwrap();
            series.amplitudes_into(black_box(&mu), &mut out);
            black_box(&out);
        })
    });
}

fn many_spheres(c: &mut Criterion) {
    let m = Complex64::new(1.5, 0.01);
    let xs: Vec<f64> = (0..10_000)
        .map(|i| 1.0 + 99.0 * i as f64 / 9_999.0)
        .collect();
    let mut solver = MieSolver::new();
    c.bench_function("mie_10k_spheres_x1_100", |b| {
        b.iter(|| {
            for &x in &xs {
                black_box(solver.solve(m, x).unwrap().efficiencies());
            }
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = efficiencies, amplitudes, many_spheres
}
criterion_main!(benches);
