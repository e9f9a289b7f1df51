//! Timing a closure: seconds per call as the median of several repeats, each long
//! enough to swamp the clock's resolution. Used by `microscatter bench` and by the
//! speed-against-accuracy charts, so both measure the same way.

use std::time::{Duration, Instant};

/// Seconds per call of `f`: after one warm-up call, the number of calls per repeat is
/// doubled until a repeat takes at least `min_time / 4`, then scaled to `min_time`; the
/// result is the median over `repeats` repeats.
pub fn seconds_per_call(min_time: Duration, repeats: usize, mut f: impl FnMut()) -> f64 {
    f();
    let mut calls = 1usize;
    loop {
        let t = Instant::now();
        for _ in 0..calls {
            f();
        }
        if t.elapsed() >= min_time / 4 || calls > 1 << 30 {
            break;
        }
        calls *= 2;
    }
    let calls = calls * 4;
    let mut samples: Vec<f64> = (0..repeats.max(1))
        .map(|_| {
            let t = Instant::now();
            for _ in 0..calls {
                f();
            }
            t.elapsed().as_secs_f64() / calls as f64
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measures_a_sleep_roughly() {
        let s = seconds_per_call(Duration::from_millis(20), 3, || {
            std::thread::sleep(Duration::from_millis(2))
        });
        assert!(s > 1.9e-3 && s < 10e-3, "{s}");
    }
}
