//! Bode plot SVG (thesis Figures 78 and 82): magnitude (dB) and phase (deg) against
//! frequency (Hz, logarithmic), with vertical markers for the bandwidth and resonances.
//!
//! Rendered with plotters' SVG backend (text as SVG `<text>`, no font files needed).

use std::path::Path;

use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::TuneError;
use crate::lti::BodeData;

/// A vertical marker line on both panels.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BodeMarker {
    /// Frequency, Hz (markers outside the plotted range are skipped).
    pub frequency_hz: f64,
    /// Label drawn at the top of the magnitude panel and in the legend.
    pub label: String,
}

impl BodeMarker {
    /// A marker.
    pub fn new(frequency_hz: f64, label: impl Into<String>) -> Self {
        Self {
            frequency_hz,
            label: label.into(),
        }
    }
}

fn check(bode: &BodeData) -> Result<(), TuneError> {
    let n = bode.frequency_hz.len();
    if n < 2 {
        return Err(TuneError::Plot(format!(
            "Bode data has {n} points; at least 2 are needed"
        )));
    }
    if bode.magnitude_db.len() != n || bode.phase_deg.len() != n {
        return Err(TuneError::Plot(format!(
            "Bode data lengths differ: {} frequencies, {} magnitudes, {} phases",
            n,
            bode.magnitude_db.len(),
            bode.phase_deg.len()
        )));
    }
    if bode
        .frequency_hz
        .iter()
        .any(|f| !f.is_finite() || *f <= 0.0)
        || bode.frequency_hz.windows(2).any(|w| w[1] <= w[0])
    {
        return Err(TuneError::Plot(
            "frequencies must be positive, finite and increasing".into(),
        ));
    }
    if bode
        .magnitude_db
        .iter()
        .chain(&bode.phase_deg)
        .any(|v| !v.is_finite())
    {
        return Err(TuneError::Plot(
            "magnitude or phase has a NaN or infinite value".into(),
        ));
    }
    Ok(())
}

fn padded_range(v: &[f64], pad_min: f64) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let pad = ((hi - lo) * 0.05).max(pad_min);
    (lo - pad, hi + pad)
}

/// Renders the Bode plot to an SVG string.
pub fn render_bode_svg(
    bode: &BodeData,
    title: &str,
    markers: &[BodeMarker],
) -> Result<String, TuneError> {
    check(bode)?;
    let e = |x: String| TuneError::Plot(x);
    let f0 = bode.frequency_hz[0];
    let f1 = bode.frequency_hz[bode.frequency_hz.len() - 1];
    let (m0, m1) = padded_range(&bode.magnitude_db, 1.0);
    let (p0, p1) = padded_range(&bode.phase_deg, 5.0);
    let marks: Vec<&BodeMarker> = markers
        .iter()
        .filter(|m| m.frequency_hz.is_finite() && m.frequency_hz >= f0 && m.frequency_hz <= f1)
        .collect();
    let palette = [RED, GREEN, MAGENTA, CYAN, BLACK];
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (900, 720)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
        let root = root
            .titled(title, ("sans-serif", 22))
            .map_err(|x| e(x.to_string()))?;
        let (upper, lower) = root.split_vertically(350);
        let mut mag = ChartBuilder::on(&upper)
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(65)
            .build_cartesian_2d((f0..f1).log_scale(), m0..m1)
            .map_err(|x| e(x.to_string()))?;
        mag.configure_mesh()
            .x_desc("Frequency (Hz)")
            .y_desc("Magnitude (dB)")
            .draw()
            .map_err(|x| e(x.to_string()))?;
        mag.draw_series(LineSeries::new(
            bode.frequency_hz
                .iter()
                .copied()
                .zip(bode.magnitude_db.iter().copied()),
            BLUE.stroke_width(2),
        ))
        .map_err(|x| e(x.to_string()))?;
        let mut ph = ChartBuilder::on(&lower)
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(65)
            .build_cartesian_2d((f0..f1).log_scale(), p0..p1)
            .map_err(|x| e(x.to_string()))?;
        ph.configure_mesh()
            .x_desc("Frequency (Hz)")
            .y_desc("Phase (deg)")
            .draw()
            .map_err(|x| e(x.to_string()))?;
        ph.draw_series(LineSeries::new(
            bode.frequency_hz
                .iter()
                .copied()
                .zip(bode.phase_deg.iter().copied()),
            BLUE.stroke_width(2),
        ))
        .map_err(|x| e(x.to_string()))?;
        for (i, m) in marks.iter().enumerate() {
            let color = palette[i % palette.len()];
            let f = m.frequency_hz;
            mag.draw_series(LineSeries::new(
                vec![(f, m0), (f, m1)],
                color.stroke_width(1),
            ))
            .map_err(|x| e(x.to_string()))?
            .label(format!("{} ({:.3} Hz)", m.label, f))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            ph.draw_series(LineSeries::new(
                vec![(f, p0), (f, p1)],
                color.stroke_width(1),
            ))
            .map_err(|x| e(x.to_string()))?;
        }
        if !marks.is_empty() {
            mag.configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::LowerLeft)
                .draw()
                .map_err(|x| e(x.to_string()))?;
        }
        root.present().map_err(|x| e(x.to_string()))?;
    }
    Ok(buf)
}

/// Writes the Bode plot of `bode` to `path` as SVG (parent directory must exist).
pub fn write_bode_svg(
    path: &Path,
    bode: &BodeData,
    title: &str,
    markers: &[BodeMarker],
) -> Result<(), TuneError> {
    let svg = render_bode_svg(bode, title, markers)?;
    std::fs::write(path, svg).map_err(|x| TuneError::Io {
        path: path.display().to_string(),
        message: x.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::{bode, FrequencyGrid, TransferFunction};

    fn data() -> BodeData {
        let g = TransferFunction::from_descending(&[100.0], &[1.0, 4.0, 100.0]).unwrap();
        bode(
            &g,
            &FrequencyGrid {
                f_min_hz: 0.01,
                f_max_hz: 100.0,
                points: 200,
            },
        )
        .unwrap()
    }

    #[test]
    fn renders_svg_with_title_axes_and_markers() {
        let svg = render_bode_svg(
            &data(),
            "G(s) test",
            &[
                BodeMarker::new(1.6, "bandwidth"),
                BodeMarker::new(1e6, "off-scale"),
            ],
        )
        .unwrap();
        assert!(svg.starts_with("<svg"));
        assert!(svg.contains("G(s) test"));
        assert!(svg.contains("Magnitude (dB)") && svg.contains("Phase (deg)"));
        assert!(svg.contains("bandwidth (1.600 Hz)"));
        assert!(!svg.contains("off-scale"));
    }

    #[test]
    fn writes_file_and_reports_errors() {
        let dir = std::env::temp_dir().join(format!("heavylift-tune-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bode.svg");
        write_bode_svg(&path, &data(), "t", &[]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("</svg>"));
        std::fs::remove_dir_all(&dir).unwrap();
        let e = write_bode_svg(Path::new("/nonexistent/dir/b.svg"), &data(), "t", &[]).unwrap_err();
        assert!(matches!(e, TuneError::Io { .. }));
        let mut bad = data();
        bad.phase_deg.pop();
        assert!(render_bode_svg(&bad, "t", &[])
            .unwrap_err()
            .to_string()
            .contains("lengths"));
        let mut bad = data();
        bad.magnitude_db[3] = f64::NAN;
        assert!(render_bode_svg(&bad, "t", &[]).is_err());
        let empty = BodeData::default();
        assert!(render_bode_svg(&empty, "t", &[]).is_err());
    }
}
