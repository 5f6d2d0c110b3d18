//! Line charts as SVG (loss curves): text stays sharp and the file stays small.

use std::fmt::Write as _;

/// One line: a name and (x, y) points.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f32, f32)>,
}

const COLORS: [&str; 6] = ["#c4544a", "#3c7dc0", "#5aa05a", "#d09a30", "#8e5fb5", "#3aa0a8"];

/// A chart with a log-scale y axis (losses span decades).
pub fn log_chart(title: &str, x_label: &str, series: &[Series]) -> String {
    let (w, h, left, right, top, bottom) = (720.0f32, 420.0f32, 70.0f32, 170.0f32, 40.0f32, 50.0f32);
    let pts = || series.iter().flat_map(|s| s.points.iter()).filter(|p| p.1 > 0.0 && p.1.is_finite());
    let xmax = pts().map(|p| p.0).filter(|x| x.is_finite()).fold(1.0f32, f32::max);
    // With no positive value to draw (no logs, or every loss 0), one decade of empty axes; the
    // decades drawn stay finite and few whatever a log holds.
    let (ymin, ymax) = if pts().next().is_none() {
        (0.1, 1.0)
    } else {
        (
            pts().map(|p| p.1).fold(f32::MAX, f32::min).max(1e-12),
            pts().map(|p| p.1).fold(0.0, f32::max).min(f32::MAX / 10.0),
        )
    };
    let ymax = ymax.max(ymin * 10.0);
    let (lo, hi) = (ymin.log10().floor(), ymax.log10().ceil());
    let px = |x: f32| left + (w - left - right) * x / xmax;
    let py = |y: f32| top + (h - top - bottom) * (1.0 - (y.log10() - lo) / (hi - lo).max(1e-6));
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<text x=\"{left}\" y=\"24\" font-size=\"15\">{title}</text>\n"
    );
    let mut d = lo;
    while d <= hi {
        let y = py(10f32.powf(d));
        let _ = writeln!(
            s,
            "<line x1=\"{left}\" x2=\"{}\" y1=\"{y:.1}\" y2=\"{y:.1}\" stroke=\"#ddd\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">1e{}</text>",
            w - right,
            left - 6.0,
            y + 4.0,
            d as i32
        );
        d += 1.0;
    }
    let _ = writeln!(
        s,
        "<line x1=\"{left}\" x2=\"{}\" y1=\"{}\" y2=\"{}\" stroke=\"#888\"/>",
        w - right,
        h - bottom,
        h - bottom
    );
    for i in 0..=4 {
        let x = xmax * i as f32 / 4.0;
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
            px(x),
            h - bottom + 18.0,
            x.round()
        );
    }
    let _ = writeln!(
        s,
        "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{x_label}</text>",
        (left + w - right) / 2.0,
        h - 10.0
    );
    for (i, ser) in series.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        let path: Vec<String> = ser
            .points
            .iter()
            .filter(|p| p.1 > 0.0 && p.1.is_finite())
            .map(|p| format!("{:.1},{:.1}", px(p.0), py(p.1)))
            .collect();
        let _ = writeln!(
            s,
            "<polyline fill=\"none\" stroke=\"{c}\" stroke-width=\"1.8\" points=\"{}\"/>",
            path.join(" ")
        );
        let ly = top + 18.0 * i as f32 + 10.0;
        let _ = writeln!(
            s,
            "<line x1=\"{}\" x2=\"{}\" y1=\"{ly}\" y2=\"{ly}\" stroke=\"{c}\" stroke-width=\"3\"/><text x=\"{}\" y=\"{}\">{}</text>",
            w - right + 12.0,
            w - right + 32.0,
            w - right + 38.0,
            ly + 4.0,
            ser.name
        );
    }
    s.push_str("</svg>\n");
    s
}

/// A loss log that is not one: which file, which line, what is wrong.
#[derive(Debug, thiserror::Error)]
#[error("{file}: line {line}: {what}")]
pub struct LogError {
    pub file: String,
    pub line: u64,
    pub what: String,
}

/// Reads a loss log (the CSV `fallgen train` writes): one series per column after the first.
pub fn csv_series(name: &str, text: &str, skip: &[&str]) -> Result<Vec<Series>, LogError> {
    let fail = |line: u64, what: String| LogError { file: name.to_string(), line, what };
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header = reader.headers().map_err(|e| fail(1, e.to_string()))?.clone();
    if header.len() < 2 {
        return Err(fail(1, "no columns after the first".into()));
    }
    let mut series: Vec<Series> =
        header.iter().skip(1).map(|h| Series { name: h.to_string(), points: Vec::new() }).collect();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map_or(0, csv::Position::line);
            fail(line, e.to_string())
        })?;
        let line = record.position().map_or(0, csv::Position::line);
        let v: Vec<f32> = record
            .iter()
            .map(|x| x.trim().parse::<f32>())
            .collect::<Result<_, _>>()
            .map_err(|_| fail(line, "not numbers".into()))?;
        for (k, s) in series.iter_mut().enumerate() {
            s.points.push((v[0], v[k + 1]));
        }
    }
    series.retain(|s| !skip.contains(&s.name.as_str()));
    Ok(series)
}

/// Grouped bar charts as SVG, one panel per metric (the evaluation table as a picture): each
/// panel's bars are the rows, with a whisker for the 95% interval.
pub fn bar_panels(title: &str, rows: &[&str], panels: &[(&str, Vec<(f32, f32)>)]) -> String {
    let (pw, ph, top, bottom, gap) = (230.0f32, 260.0f32, 50.0f32, 40.0f32, 20.0f32);
    let legend = 22.0 * rows.len() as f32 + 10.0;
    let w = gap + panels.len() as f32 * (pw + gap);
    let h = top + ph + bottom + legend;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<text x=\"{gap}\" y=\"24\" font-size=\"15\">{title}</text>\n"
    );
    for (i, (name, values)) in panels.iter().enumerate() {
        let x0 = gap + i as f32 * (pw + gap);
        let vmax = values.iter().map(|(v, c)| v + c).fold(0.0f32, f32::max).max(1e-6) * 1.15;
        let y = |v: f32| top + ph - ph * v / vmax;
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"13\">{name}</text>",
            x0 + pw / 2.0,
            top - 10.0
        );
        let _ = writeln!(
            s,
            "<line x1=\"{x0}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"#888\"/>",
            top + ph,
            x0 + pw,
            top + ph
        );
        let bw = pw / (values.len() as f32 + 1.0);
        for (k, (v, c)) in values.iter().enumerate() {
            let bx = x0 + bw * (k as f32 + 0.5);
            let color = COLORS[k % COLORS.len()];
            let _ = writeln!(
                s,
                "<rect x=\"{bx:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"{color}\"/>",
                y(*v),
                bw * 0.8,
                (top + ph - y(*v)).max(0.0)
            );
            let cx = bx + bw * 0.4;
            if *c > 0.0 {
                let _ = writeln!(
                    s,
                    "<line x1=\"{cx:.1}\" y1=\"{:.1}\" x2=\"{cx:.1}\" y2=\"{:.1}\" stroke=\"black\"/>",
                    y(v + c),
                    y((v - c).max(0.0))
                );
            }
            let _ = writeln!(
                s,
                "<text x=\"{cx:.1}\" y=\"{:.1}\" text-anchor=\"middle\" font-size=\"10\">{}</text>",
                y(v + c) - 4.0,
                short(*v)
            );
        }
    }
    for (k, r) in rows.iter().enumerate() {
        let ly = top + ph + bottom + 22.0 * k as f32;
        let _ = writeln!(
            s,
            "<rect x=\"{gap}\" y=\"{ly}\" width=\"14\" height=\"14\" fill=\"{}\"/>",
            COLORS[k % COLORS.len()]
        );
        let _ = writeln!(s, "<text x=\"{}\" y=\"{}\">{r}</text>", gap + 20.0, ly + 12.0);
    }
    s.push_str("</svg>\n");
    s
}

fn short(v: f32) -> String {
    if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// No log, or a log whose every loss is 0, draws empty axes: before, the decades ran from
    /// f32::MAX's to infinity and the chart grew until the process was killed.
    #[test]
    fn a_chart_with_nothing_to_draw_is_small() {
        for series in [vec![], vec![Series { name: "zero".into(), points: vec![(0.0, 0.0), (1.0, 0.0)] }]] {
            let svg = log_chart("t", "epoch", &series);
            assert!(svg.len() < 10_000, "{} bytes", svg.len());
            assert!(svg.ends_with("</svg>\n") || svg.ends_with("</svg>"), "{svg}");
        }
    }

    #[test]
    fn charts_read_the_training_log() {
        let csv = "epoch,params,kl,steps_per_s\n1,0.5,0.8,7\n2,0.1,0.7,7\n3,0.05,0.7,7\n";
        let s = csv_series("log.csv", csv, &["steps_per_s"]).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].points[2], (3.0, 0.05));
        let svg = log_chart("losses", "epoch", &s);
        assert!(svg.starts_with("<svg") && svg.contains("params") && svg.contains("polyline"));
        assert_eq!(csv_series("bad.csv", "epoch,a\n1,x\n", &[]).unwrap_err().line, 2);
        let short = csv_series("short.csv", "epoch,a\n1,0.5\n2\n", &[]).unwrap_err();
        assert_eq!((short.line, short.file.as_str()), (3, "short.csv"), "{short}");
    }
}
