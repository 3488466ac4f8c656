//! Metric helpers shared by the experiments: path tracking error, settling time, area
//! coverage, bounce counting, statistics.

use nalgebra::Vector3;

/// Distance from `p` to the segment `a`–`b`.
pub fn point_segment_distance(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    if len2 <= f64::EPSILON {
        return (p - a).norm();
    }
    let t = ((p - a).dot(&ab) / len2).clamp(0.0, 1.0);
    (p - (a + ab * t)).norm()
}

/// Tracking error "perpendicular to the desired path, so lag does not count" (3.2.1):
/// for each actual sample `i`, the distance to the desired polyline, searched over the
/// desired samples from `i − window_back` to `i + window_ahead` (the actual point lags the
/// desired one; the window keeps a point from matching a far-away part of a path that
/// comes back on itself). `actual` and `desired` are sampled at the same instants.
pub fn perpendicular_tracking_error(
    actual: &[Vector3<f64>],
    desired: &[Vector3<f64>],
    window_back: usize,
    window_ahead: usize,
) -> Vec<f64> {
    let n = desired.len();
    actual
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if n == 0 {
                return f64::NAN;
            }
            if n == 1 {
                return (p - desired[0]).norm();
            }
            let lo = i.saturating_sub(window_back).min(n - 2);
            let hi = (i + window_ahead).min(n - 1).max(lo + 1);
            (lo..hi)
                .map(|k| point_segment_distance(p, &desired[k], &desired[k + 1]))
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}

/// Mean of finite values (NaN when none).
pub fn mean(v: &[f64]) -> f64 {
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if f.is_empty() {
        f64::NAN
    } else {
        f.iter().sum::<f64>() / f.len() as f64
    }
}

/// Maximum of finite values (NaN when none).
pub fn max(v: &[f64]) -> f64 {
    v.iter()
        .copied()
        .filter(|x| x.is_finite())
        .fold(f64::NAN, f64::max)
}

/// Minimum of finite values (NaN when none).
pub fn min(v: &[f64]) -> f64 {
    v.iter()
        .copied()
        .filter(|x| x.is_finite())
        .fold(f64::NAN, f64::min)
}

/// Root mean square of finite values.
pub fn rms(v: &[f64]) -> f64 {
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if f.is_empty() {
        f64::NAN
    } else {
        (f.iter().map(|x| x * x).sum::<f64>() / f.len() as f64).sqrt()
    }
}

/// The first time after which `y` stays within `band` of `target` until the end
/// (NaN if it never settles). `t` and `y` have the same length.
pub fn settling_time(t: &[f64], y: &[f64], target: f64, band: f64) -> f64 {
    let mut settled_from = None;
    for (i, v) in y.iter().enumerate() {
        if (v - target).abs() <= band {
            if settled_from.is_none() {
                settled_from = Some(i);
            }
        } else {
            settled_from = None;
        }
    }
    settled_from.map(|i| t[i]).unwrap_or(f64::NAN)
}

/// Number of times contact is lost after the first touch: transitions of `force > on`
/// to `force < off` (hysteresis), counted after the first time `force > on`.
pub fn count_contact_losses(force: &[f64], on: f64, off: f64) -> usize {
    let mut in_contact = false;
    let mut touched = false;
    let mut losses = 0;
    for &f in force {
        if !in_contact && f > on {
            in_contact = true;
            touched = true;
        } else if in_contact && f < off {
            in_contact = false;
            if touched {
                losses += 1;
            }
        }
    }
    losses
}

/// Area (m²) of the set of points within `radius` of the 2-D path `pts`, by rasterising
/// on a grid of `cell` metres (Figures 31/33: "area covered with a 5 mm tolerance").
pub fn covered_area(pts: &[(f64, f64)], radius: f64, cell: f64) -> f64 {
    if pts.is_empty() || radius <= 0.0 || cell <= 0.0 {
        return 0.0;
    }
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    x0 -= radius;
    y0 -= radius;
    x1 += radius;
    y1 += radius;
    let nx = ((x1 - x0) / cell).ceil() as usize + 1;
    let ny = ((y1 - y0) / cell).ceil() as usize + 1;
    if nx.saturating_mul(ny) > 50_000_000 {
        return f64::NAN;
    }
    let mut grid = vec![false; nx * ny];
    let r_cells = (radius / cell).ceil() as isize;
    let r2 = radius * radius;
    // Densify the path so that consecutive points are at most a cell apart.
    let mut dense = Vec::with_capacity(pts.len());
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let d = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let steps = (d / cell).ceil().max(1.0) as usize;
        for k in 0..steps {
            let s = k as f64 / steps as f64;
            dense.push((a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1)));
        }
    }
    dense.push(*pts.last().unwrap_or(&(0.0, 0.0)));
    for &(x, y) in &dense {
        let ci = ((x - x0) / cell) as isize;
        let cj = ((y - y0) / cell) as isize;
        for di in -r_cells..=r_cells {
            for dj in -r_cells..=r_cells {
                let (i, j) = (ci + di, cj + dj);
                if i < 0 || j < 0 || i as usize >= nx || j as usize >= ny {
                    continue;
                }
                let cx = x0 + (i as f64 + 0.5) * cell;
                let cy = y0 + (j as f64 + 0.5) * cell;
                if (cx - x).powi(2) + (cy - y).powi(2) <= r2 {
                    grid[j as usize * nx + i as usize] = true;
                }
            }
        }
    }
    grid.iter().filter(|&&b| b).count() as f64 * cell * cell
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracking_error_ignores_lag() {
        // Actual follows a straight desired path with a lag of 5 samples and a 1 cm offset.
        let desired: Vec<Vector3<f64>> = (0..100)
            .map(|i| Vector3::new(i as f64 * 0.01, 0.0, 0.0))
            .collect();
        let actual: Vec<Vector3<f64>> = (0..100)
            .map(|i| Vector3::new((i as f64 - 5.0).max(0.0) * 0.01, 0.01, 0.0))
            .collect();
        let e = perpendicular_tracking_error(&actual, &desired, 50, 5);
        assert!(e.iter().all(|v| (v - 0.01).abs() < 1e-12), "{e:?}");
    }

    #[test]
    fn covered_area_of_a_point_and_a_line() {
        let a = covered_area(&[(0.0, 0.0)], 0.005, 0.0002);
        let disk = std::f64::consts::PI * 0.005f64.powi(2);
        assert!((a - disk).abs() / disk < 0.03, "{a} vs {disk}");
        let line = covered_area(&[(0.0, 0.0), (0.1, 0.0)], 0.005, 0.0002);
        let expect = 0.1 * 0.01 + disk;
        assert!((line - expect).abs() / expect < 0.03, "{line} vs {expect}");
    }

    #[test]
    fn settling_and_bounces() {
        let t: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let y = [0.0, 5.0, 12.0, 8.0, 10.5, 9.8, 10.1, 10.0, 9.9, 10.0];
        assert_eq!(settling_time(&t, &y, 10.0, 0.6), 4.0);
        let f = [0.0, 5.0, 0.0, 6.0, 0.1, 7.0, 7.0];
        assert_eq!(count_contact_losses(&f, 1.0, 0.5), 2);
    }
}
