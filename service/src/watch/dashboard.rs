//! The dashboard of `tendond watch`, drawn from a [`ViewState`] alone so
//! that it renders the same on a terminal and on ratatui's `TestBackend`.

use protocol::{CommandMode, PlantLink};
use ratatui::Frame;
use ratatui::layout::{Alignment, Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Block, Chart, Dataset, GraphType, Paragraph, Sparkline};

use super::view::{Percentiles, ViewState, WINDOW_S};

/// Draws the whole dashboard.
pub fn draw(frame: &mut Frame, v: &ViewState) {
    let area = frame.area();
    let Some(r) = v.latest.filter(|_| v.connected) else {
        draw_absent(frame, area, v);
        return;
    };
    let [title, chart, modes, panels] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(8),
        Constraint::Length(3),
        Constraint::Length(9),
    ])
    .areas(area);
    let plant = PlantLink::from_u8(r.plant_state).map_or("?", |p| p.as_str());
    frame.render_widget(
        Paragraph::new(Line::from(vec![
            Span::styled(" tendond watch ", Style::new().add_modifier(Modifier::BOLD)),
            Span::raw(format!(
                "· instance {} · plant {plant} · mode {} · cycle {} · q quits",
                v.instance,
                mode_name(r.command.status),
                r.cycles
            )),
        ])),
        title,
    );
    draw_forces(frame, chart, v, r.threshold_n);
    draw_modes(frame, modes, v);
    let [peaks, timing, beliefs] = Layout::horizontal([
        Constraint::Percentage(30),
        Constraint::Percentage(40),
        Constraint::Percentage(30),
    ])
    .areas(panels);
    draw_peaks(frame, peaks, v, r.threshold_n);
    draw_timing(frame, timing, v);
    draw_beliefs(frame, beliefs, v);
}

fn mode_name(code: u8) -> &'static str {
    CommandMode::name_of(code).unwrap_or("?")
}

/// The message in place of the dashboard while no tendond publishes.
fn draw_absent(frame: &mut Frame, area: Rect, v: &ViewState) {
    let [_, middle, _] = Layout::vertical([
        Constraint::Fill(1),
        Constraint::Length(3),
        Constraint::Fill(1),
    ])
    .areas(area);
    let text = vec![
        Line::from(format!("no tendond on instance {}", v.instance)),
        Line::from("waiting for its telemetry · q quits"),
    ];
    frame.render_widget(Paragraph::new(text).alignment(Alignment::Center), middle);
}

fn draw_forces(frame: &mut Frame, area: Rect, v: &ViewState, threshold_n: f64) {
    let tendon: Vec<(f64, f64)> = v
        .points
        .iter()
        .map(|p| (p.plant_time_s, p.tendon_force_n))
        .collect();
    let actuator: Vec<(f64, f64)> = v
        .points
        .iter()
        .map(|p| (p.plant_time_s, p.actuator_force_n))
        .collect();
    let t_end = v.points.back().map_or(0.0, |p| p.plant_time_s);
    let t_start = t_end - WINDOW_S;
    let line = [(t_start, threshold_n), (t_end, threshold_n)];
    let top = v
        .points
        .iter()
        .map(|p| p.tendon_force_n.max(p.actuator_force_n))
        .filter(|f| f.is_finite())
        .fold(threshold_n * 1.2, f64::max);
    let datasets = vec![
        curve(format!("threshold {threshold_n:.0} N"), Color::Red, &line),
        curve("tendon force".to_owned(), Color::Cyan, &tendon),
        curve("actuator force".to_owned(), Color::Yellow, &actuator),
    ];
    let chart = Chart::new(datasets)
        .block(Block::bordered().title(format!(" Forces (N), last {WINDOW_S:.0} s of plant time ")))
        .x_axis(
            Axis::default()
                .bounds([t_start, t_end])
                .labels([format!("{t_start:.1} s"), format!("{t_end:.1} s")]),
        )
        .y_axis(Axis::default().bounds([0.0, top]).labels([
            "0".to_owned(),
            format!("{:.0}", top / 2.0),
            format!("{top:.0}"),
        ]));
    frame.render_widget(chart, area);
}

/// One line of the forces chart, drawn in braille.
fn curve(name: String, color: Color, points: &[(f64, f64)]) -> Dataset<'_> {
    Dataset::default()
        .name(name)
        .marker(Marker::Braille)
        .graph_type(GraphType::Line)
        .style(Style::new().fg(color))
        .data(points)
}

fn mode_glyph(code: u8) -> (char, Color) {
    match CommandMode::try_from(code) {
        Ok(CommandMode::Idle) => ('·', Color::DarkGray),
        Ok(CommandMode::Assisting) => ('A', Color::Green),
        Ok(CommandMode::Degraded) => ('D', Color::Yellow),
        Ok(CommandMode::FallbackShiftedPlan) => ('S', Color::Magenta),
        Ok(CommandMode::FallbackPd) => ('P', Color::Magenta),
        Ok(CommandMode::FallbackZero) => ('Z', Color::Red),
        Err(_) => ('?', Color::Red),
    }
}

/// The mode over the window, one character per column: the most severe
/// mode of the ticks that column covers.
fn draw_modes(frame: &mut Frame, area: Rect, v: &ViewState) {
    let width = usize::from(area.width.saturating_sub(2)).max(1);
    let n = v.points.len();
    let per_column = n.div_ceil(width).max(1);
    let spans: Vec<Span> = (0..n.div_ceil(per_column))
        .map(|col| {
            let worst = v
                .points
                .range(col * per_column..((col + 1) * per_column).min(n))
                .map(|p| p.mode)
                .max()
                .unwrap_or(0);
            let (ch, color) = mode_glyph(worst);
            Span::styled(ch.to_string(), Style::new().fg(color))
        })
        .collect();
    frame.render_widget(
        Paragraph::new(Line::from(spans)).block(
            Block::bordered()
                .title(" Mode (· idle, A assisting, D degraded, S shifted plan, P PD, Z zero) "),
        ),
        area,
    );
}

fn draw_peaks(frame: &mut Frame, area: Rect, v: &ViewState, threshold_n: f64) {
    let over = v
        .peaks
        .iter()
        .filter(|p| p.tendon_force_n > threshold_n)
        .count();
    let max = v
        .peaks
        .iter()
        .map(|p| p.tendon_force_n)
        .fold(f64::NAN, f64::max);
    let mut lines = vec![Line::from(format!(
        "hops {} · last {} over threshold {over}",
        v.hops,
        v.peaks.len()
    ))];
    if max.is_finite() {
        lines.push(Line::from(format!(
            "max of the last {}: {max:.0} N",
            v.peaks.len()
        )));
    }
    for chunk in v.peaks.iter().rev().collect::<Vec<_>>().chunks(4) {
        let spans: Vec<Span> = chunk
            .iter()
            .map(|p| {
                let style = if p.tendon_force_n > threshold_n {
                    Style::new().fg(Color::Red)
                } else {
                    Style::new()
                };
                Span::styled(format!("{:>6.0}", p.tendon_force_n), style)
            })
            .collect();
        lines.push(Line::from(spans));
    }
    frame.render_widget(
        Paragraph::new(lines).block(Block::bordered().title(" Hop peaks (N), newest first ")),
        area,
    );
}

fn latency_line(name: &str, p: Percentiles) -> Line<'static> {
    let us = |ns: u64| ns as f64 / 1e3;
    Line::from(format!(
        "{name:<13}{:>9.1}{:>9.1}{:>9.1}",
        us(p.p50_ns),
        us(p.p99_ns),
        us(p.max_ns)
    ))
}

fn draw_timing(frame: &mut Frame, area: Rect, v: &ViewState) {
    let Some(r) = &v.latest else { return };
    let lines = vec![
        Line::from(format!(
            "deadline misses {} (in view {}) · rejected {} · fallbacks {}",
            r.deadline_misses, v.misses_seen, r.rejected_samples, r.fallbacks
        )),
        Line::from(format!(
            "{:<13}{:>9}{:>9}{:>9}",
            "latency µs", "p50", "p99", "max"
        )),
        latency_line("update", v.update_latency()),
        latency_line("tick→command", v.tick_to_command_latency()),
        latency_line("wake-up", v.wakeup_latency()),
        Line::from(format!(
            "records {} · stream lost {} · ring dropped {}",
            v.received, v.stream_lost, r.telemetry_dropped
        )),
    ];
    frame.render_widget(
        Paragraph::new(lines).block(Block::bordered().title(" Deadlines and latency ")),
        area,
    );
}

fn draw_beliefs(frame: &mut Frame, area: Rect, v: &ViewState) {
    let Some(r) = &v.latest else { return };
    let block = Block::bordered().title(" Controller ");
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let [text, spark] = Layout::vertical([Constraint::Length(4), Constraint::Min(1)]).areas(inner);
    let (peak_i, peak_u) = r.excitation_prediction.iter().copied().enumerate().fold(
        (0, f64::NEG_INFINITY),
        |a, (i, u)| if u > a.1 { (i, u) } else { a },
    );
    let rmse = if r.excitation_prediction_rmse.is_finite() {
        format!("{:.4}", r.excitation_prediction_rmse)
    } else {
        "-".to_owned()
    };
    let lines = vec![
        Line::from(format!("mass estimate {:.2} kg", r.mass_estimate_kg)),
        Line::from(format!("excitation prediction RMSE {rmse}")),
        Line::from(format!(
            "expected peak u {:.2} in {:.0} ms",
            peak_u.max(0.0),
            peak_i as f64 * r.excitation_prediction_dt_s * 1e3
        )),
        Line::from(format!(
            "predicted tendon peak {:.0} N",
            r.command.predicted_peak_n
        )),
    ];
    frame.render_widget(Paragraph::new(lines), text);
    let data: Vec<u64> = r
        .excitation_prediction
        .iter()
        .map(|u| (u.clamp(0.0, 1.0) * 100.0) as u64)
        .collect();
    frame.render_widget(
        Sparkline::default()
            .data(&data)
            .max(100)
            .style(Style::new().fg(Color::Green)),
        spark,
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::TelemetryRecord;
    use ratatui::Terminal;
    use ratatui::backend::TestBackend;

    /// The screen as text, one line per row.
    fn render(v: &ViewState, width: u16, height: u16) -> String {
        let mut terminal = Terminal::new(TestBackend::new(width, height)).unwrap();
        terminal.draw(|f| draw(f, v)).unwrap();
        let buffer = terminal.backend().buffer();
        let mut text = String::new();
        for y in 0..height {
            for x in 0..width {
                text.push_str(buffer[(x, y)].symbol());
            }
            text.push('\n');
        }
        text
    }

    /// Three hops peaking at 2950, 3120 and 2980 N, the last ticks assisting.
    fn hopping_view() -> ViewState {
        let mut v = ViewState::new("lab-3");
        v.connected = true;
        let peaks = [2950.0, 3120.0, 2980.0];
        let mut cycles = 0;
        for (hop, peak) in peaks.iter().enumerate() {
            for i in 0..40 {
                cycles += 1;
                let phase = i as f64 / 40.0;
                let force = 100.0 + (peak - 100.0) * (std::f64::consts::PI * phase).sin().max(0.0);
                let mut r = TelemetryRecord {
                    cycles,
                    threshold_n: 3000.0,
                    mass_estimate_kg: 71.5,
                    excitation_prediction_rmse: 0.0412,
                    excitation_prediction_dt_s: 0.01,
                    deadline_misses: 2,
                    rejected_samples: 1,
                    deadline_missed: u8::from(cycles == 7),
                    ..TelemetryRecord::default()
                };
                r.excitation_prediction[6] = 0.87;
                r.sample.plant_time_s = (hop * 40 + i) as f64 * 0.01;
                r.sample.tendon_force_n = force;
                r.sample.tick_mono_ns = 1_000_000 * cycles;
                r.sample.publish_mono_ns = r.sample.tick_mono_ns + 20_000;
                r.wake_mono_ns = r.sample.publish_mono_ns + 50_000;
                r.command.solve_time_ns = 800_000;
                r.command.publish_mono_ns = r.wake_mono_ns + 900_000;
                r.command.status = if i > 10 {
                    CommandMode::Assisting.into()
                } else {
                    0
                };
                r.command.actuator_force_n = if i > 10 { 250.0 } else { 0.0 };
                v.push(&r);
            }
        }
        // The last hop ends when the force falls once more.
        let mut end = v.latest.unwrap();
        end.cycles += 1;
        end.sample.plant_time_s += 0.01;
        end.sample.tendon_force_n = 100.0;
        v.push(&end);
        v
    }

    #[test]
    fn the_dashboard_shows_threshold_mode_peaks_misses_latency_and_beliefs() {
        let screen = render(&hopping_view(), 130, 36);
        eprintln!("{screen}");
        for wanted in [
            "instance lab-3",
            "mode assisting",
            "threshold 3000 N",
            "tendon force",
            "actuator force",
            "hops 3",
            "3120",
            "2980",
            "over threshold 1",
            "deadline misses 2 (in view 1)",
            "rejected 1",
            "p99",
            "update",
            "800.",
            "tick→command",
            "mass estimate 71.50 kg",
            "RMSE 0.0412",
            "expected peak u 0.87 in 60 ms",
        ] {
            assert!(
                screen.contains(wanted),
                "`{wanted}` not on screen:\n{screen}"
            );
        }
        // The mode strip shows both modes of the window.
        assert!(screen.contains("·") && screen.contains("AAA"), "{screen}");
    }

    #[test]
    fn without_a_tendond_the_dashboard_says_so() {
        let mut v = hopping_view();
        v.connected = false;
        let screen = render(&v, 80, 20);
        assert!(screen.contains("no tendond on instance lab-3"), "{screen}");
        let screen = render(&ViewState::new("lab-4"), 80, 20);
        assert!(screen.contains("no tendond on instance lab-4"), "{screen}");
    }
}
