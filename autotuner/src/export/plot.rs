//! A hand-written SVG of a closed-loop run, laid out like the paper's Figure 13: the reference
//! and the altitude over time (top), the commanded and actual thrust over time (bottom).

use crate::sim::Trace;
use std::fmt::Write as _;

const W: f64 = 720.0;
const PANEL_H: f64 = 260.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 40.0;
const GAP: f64 = 60.0;

/// A "nice" tick step for a span.
fn tick_step(span: f64) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / 5.0;
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    p * if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Finite range of some series, padded; (0, 1) if empty.
fn range<'a>(series: impl IntoIterator<Item = &'a [f64]>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for &v in s.iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-9 {
        return (lo - 0.5, hi + 0.5);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

struct Panel {
    y0: f64,
    t: (f64, f64),
    v: (f64, f64),
}

impl Panel {
    fn x(&self, t: f64) -> f64 {
        LEFT + (t - self.t.0) / (self.t.1 - self.t.0) * (W - LEFT - RIGHT)
    }
    fn y(&self, v: f64) -> f64 {
        self.y0 + PANEL_H - (v - self.v.0) / (self.v.1 - self.v.0) * PANEL_H
    }

    fn axes(&self, s: &mut String, ylabel: &str) {
        let _ = writeln!(
            s,
            r##"<rect x="{LEFT}" y="{}" width="{}" height="{PANEL_H}" fill="none" stroke="#333"/>"##,
            self.y0,
            W - LEFT - RIGHT
        );
        let dt = tick_step(self.t.1 - self.t.0);
        let mut t = (self.t.0 / dt).ceil() * dt;
        while t <= self.t.1 + 1e-12 {
            let x = self.x(t);
            let _ = writeln!(
                s,
                r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#ddd"/><text x="{x:.1}" y="{:.1}" font-size="11" text-anchor="middle">{}</text>"##,
                self.y0,
                self.y0 + PANEL_H,
                self.y0 + PANEL_H + 14.0,
                fmt_tick(t, dt)
            );
            t += dt;
        }
        let dv = tick_step(self.v.1 - self.v.0);
        let mut v = (self.v.0 / dv).ceil() * dv;
        while v <= self.v.1 + 1e-12 {
            let y = self.y(v);
            let _ = writeln!(
                s,
                r##"<line x1="{LEFT}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" font-size="11" text-anchor="end">{}</text>"##,
                W - RIGHT,
                LEFT - 6.0,
                y + 4.0,
                fmt_tick(v, dv)
            );
            v += dv;
        }
        let _ = writeln!(
            s,
            r#"<text x="16" y="{:.1}" font-size="12" transform="rotate(-90 16 {:.1})" text-anchor="middle">{}</text>"#,
            self.y0 + PANEL_H / 2.0,
            self.y0 + PANEL_H / 2.0,
            escape(ylabel)
        );
    }

    fn line(&self, s: &mut String, t: &[f64], v: &[f64], colour: &str, dash: &str) {
        let mut d = String::new();
        let mut pen_down = false;
        for (&ti, &vi) in t.iter().zip(v) {
            if !(ti.is_finite() && vi.is_finite()) {
                pen_down = false;
                continue;
            }
            let _ = write!(
                d,
                "{}{:.2},{:.2} ",
                if pen_down { "L" } else { "M" },
                self.x(ti),
                self.y(vi)
            );
            pen_down = true;
        }
        let _ = writeln!(
            s,
            r#"<path d="{}" fill="none" stroke="{colour}" stroke-width="1.5" stroke-dasharray="{dash}"/>"#,
            d.trim_end()
        );
    }
}

fn fmt_tick(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10()).ceil() as usize
    };
    format!("{v:.decimals$}")
}

fn legend(s: &mut String, x: f64, y: f64, items: &[(&str, &str, &str)]) {
    for (i, (label, colour, dash)) in items.iter().enumerate() {
        let yy = y + 16.0 * i as f64;
        let _ = writeln!(
            s,
            r#"<line x1="{x}" y1="{yy}" x2="{}" y2="{yy}" stroke="{colour}" stroke-width="1.5" stroke-dasharray="{dash}"/><text x="{}" y="{}" font-size="11">{}</text>"#,
            x + 24.0,
            x + 30.0,
            yy + 4.0,
            escape(label)
        );
    }
}

/// The opening of an SVG document of height `h` [px]: white background and the title.
fn document_start(title: &str, h: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{h}" viewBox="0 0 {W} {h}" font-family="sans-serif">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="22" font-size="14" text-anchor="middle">{}</text>"#,
        W / 2.0,
        escape(title)
    );
    s
}

/// The SVG document of `trace` with `title`.
pub fn figure13_svg(title: &str, trace: &Trace) -> String {
    let h = TOP + 2.0 * PANEL_H + GAP + 40.0;
    let trange = match (trace.t.first(), trace.t.last()) {
        (Some(&a), Some(&b)) if b > a => (a, b),
        _ => (0.0, 1.0),
    };
    let mut s = document_start(title, h);
    let top = Panel {
        y0: TOP,
        t: trange,
        v: range([trace.z_ref.as_slice(), trace.z.as_slice(), trace.z_meas.as_slice()]),
    };
    top.axes(&mut s, "altitude [m]");
    top.line(&mut s, &trace.t, &trace.z_meas, "#ff7f0e", "2 2");
    top.line(&mut s, &trace.t, &trace.z_ref, "#1f77b4", "6 4");
    top.line(&mut s, &trace.t, &trace.z, "#d62728", "none");
    legend(
        &mut s,
        W - RIGHT - 150.0,
        TOP + 16.0,
        &[
            ("z_ref (reference)", "#1f77b4", "6 4"),
            ("z (true, closed loop)", "#d62728", "none"),
            ("z the controller saw", "#ff7f0e", "2 2"),
        ],
    );
    let bottom = Panel {
        y0: TOP + PANEL_H + GAP,
        t: trange,
        v: range([trace.thrust_cmd.as_slice(), trace.thrust.as_slice()]),
    };
    bottom.axes(&mut s, "thrust [N]");
    bottom.line(&mut s, &trace.t, &trace.thrust_cmd, "#2ca02c", "6 4");
    bottom.line(&mut s, &trace.t, &trace.thrust, "#9467bd", "none");
    legend(
        &mut s,
        W - RIGHT - 150.0,
        bottom.y0 + 16.0,
        &[("thrust command", "#2ca02c", "6 4"), ("thrust", "#9467bd", "none")],
    );
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" font-size="12" text-anchor="middle">time [s]</text>"#,
        (LEFT + W - RIGHT) / 2.0,
        h - 8.0
    );
    s.push_str("</svg>\n");
    s
}

/// The SVG of the energy-vs-landing-time front with every profile of Table 1 as a marker.
pub fn pareto_svg(title: &str, p: &crate::energy::Pareto) -> String {
    let h = TOP + PANEL_H + 60.0;
    let t: Vec<f64> = p.front.iter().map(|f| f.t_land).collect();
    let e: Vec<f64> = p.front.iter().map(|f| f.energy).collect();
    let pt: Vec<f64> = p.profiles.iter().map(|r| r.energy_span).collect();
    let pe: Vec<f64> = p.profiles.iter().map(|r| r.energy).collect();
    let mut s = document_start(title, h);
    let panel = Panel {
        y0: TOP,
        t: range([t.as_slice(), pt.as_slice()]),
        v: range([e.as_slice(), pe.as_slice()]),
    };
    panel.axes(&mut s, "energy [J]");
    panel.line(&mut s, &t, &e, "#1f77b4", "none");
    for (r, (&x, &y)) in p.profiles.iter().zip(pt.iter().zip(&pe)) {
        let _ = writeln!(
            s,
            r##"<circle cx="{:.1}" cy="{:.1}" r="4" fill="#d62728"/><text x="{:.1}" y="{:.1}" font-size="11">{}</text>"##,
            panel.x(x),
            panel.y(y),
            panel.x(x) + 6.0,
            panel.y(y) - 6.0,
            escape(&format!("{} ({:.2} J)", r.profile, r.energy))
        );
    }
    legend(
        &mut s,
        W - RIGHT - 230.0,
        TOP + 16.0,
        &[("least energy for the landing time", "#1f77b4", "none")],
    );
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" font-size="12" text-anchor="middle">landing time [s]</text>"#,
        (LEFT + W - RIGHT) / 2.0,
        h - 8.0
    );
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svg_is_well_formed_and_scaled() {
        let t: Vec<f64> = (0..=100).map(|k| k as f64 * 0.05).collect();
        let z_ref: Vec<f64> = t.iter().map(|t| 2.0 - 0.3 * t).collect();
        let trace = Trace {
            z: z_ref.iter().map(|z| z + 0.01).collect(),
            vz_ref: vec![0.0; t.len()],
            vz: vec![0.0; t.len()],
            z_meas: z_ref.iter().map(|z| z - 0.01).collect(),
            vz_meas: vec![0.0; t.len()],
            z_sonar: vec![f64::NAN; t.len()],
            thrust_cmd: vec![0.667; t.len()],
            thrust: vec![0.667; t.len()],
            energy: vec![0.0; t.len()],
            z_ref,
            t,
        };
        let svg = figure13_svg("minimum_time <Kp=1>", &trace);
        let doc = roxmltree::Document::parse(&svg).expect("well-formed XML");
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        assert_eq!(doc.descendants().filter(|n| n.has_tag_name("path")).count(), 5);
        assert!(svg.contains("minimum_time &lt;Kp=1&gt;"));
        // Every path coordinate inside the drawing.
        for p in doc.descendants().filter(|n| n.has_tag_name("path")) {
            for pair in p.attribute("d").unwrap_or_default().split_whitespace() {
                let xy: Vec<f64> = pair[1..].split(',').map(|v| v.parse().expect("number")).collect();
                assert!(xy[0] >= LEFT - 1e-9 && xy[0] <= W - RIGHT + 1e-9, "{pair}");
            }
        }
    }

    #[test]
    fn empty_and_flat_traces_do_not_panic() {
        let svg = figure13_svg("empty", &Trace::default());
        assert!(roxmltree::Document::parse(&svg).is_ok());
        assert_eq!(tick_step(0.0), 1.0);
        assert!((tick_step(1.5) - 0.2).abs() < 1e-12);
    }
}
