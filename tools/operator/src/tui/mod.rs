//! `efds-operator tui`: the operator console. One screen with the watchdog's and the PLC's
//! state, limit hits and refusals by kind, every stage's loop times, the end-to-end
//! latency, the strokes and the tilt against their limits; keys for start, park, reset
//! and e-stop.
//!
//! It never slows the pipeline down: passive subscribers only (no listener, so no stage
//! ever wakes it), polled and drained on its own ~25 Hz frame clock. Its command
//! publishers live as long as the connection (a publisher made per key press could go
//! before the watchdog took its sample). When there is no pipeline, or it goes quiet for
//! a second, it lets go of every port (so that a new supervisor can create the services
//! again) and tries to open them again every second. The terminal is restored on every
//! way out: `q`, Ctrl-C, SIGINT/SIGTERM, an error, a panic.

pub mod model;

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context;
use efds_config::Config;
use efds_runtime::clock::monotonic_ns;
use efds_runtime::ports::{
    Ipc, Node, PassiveSubscriber, PortError, SamplePublisher, SampleService, ServiceScope,
};
use efds_runtime::signals::ShutdownFlag;
use ratatui::crossterm::event::{self, Event, KeyEventKind};
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Cell as TableCell, Paragraph, Row, Sparkline, Table, Wrap};
use ratatui::{DefaultTerminal, Frame};
use shared_types::{
    ActuatorCommand, ApprovedSetpoint, OperatorCommand, OperatorCommandKind, PlcStatus,
    SampleHeader, StageHeartbeat, StageId, WatchdogState, WatchdogStatus, MAX_ACTUATORS,
    OPERATOR_ESTOP,
};

use model::{Action, Cell, Gauge, Model, Zone};

/// The frame period (drawing and polling), about 25 Hz.
const FRAME: Duration = Duration::from_millis(40);
/// How often a missing pipeline is looked for again.
const RETRY: Duration = Duration::from_secs(1);
/// How long after a start, park or reset its publisher is replaced by a fresh one: the
/// operator services keep each publisher's last sample as history for a subscriber that
/// joins later, and a long-lived publisher's old "start" must not be what a new watchdog
/// reads first. (An e-stop in the history is harmless; its publisher stays.)
const RENEW_AFTER: Duration = Duration::from_secs(1);

/// Run the console until `q`, Ctrl-C, SIGINT or SIGTERM.
pub fn run(node: &Node<Ipc>, config: &Config) -> anyhow::Result<()> {
    // SIGINT/SIGTERM from outside end the loop like `q` (in raw mode Ctrl-C is a key).
    let shutdown = ShutdownFlag::install().context("cannot install SIGINT/SIGTERM handlers")?;
    // Restores the terminal however this function is left (try_init also installs a
    // panic hook that restores it before the panic message).
    let _restore = RestoreTerminal;
    let mut terminal = ratatui::try_init().context("cannot set up the terminal")?;
    Console::new(node, config).run(&mut terminal, &shutdown)
}

/// Leaves raw mode and the alternate screen when dropped.
struct RestoreTerminal;

impl Drop for RestoreTerminal {
    fn drop(&mut self) {
        ratatui::restore();
    }
}

/// The names of plc-udp's refusal kinds, in the order of `PlcStatus::rejected_by_kind`.
fn rejection_names() -> Vec<&'static str> {
    efds_plc_udp::guard::Rejection::ALL
        .iter()
        .map(|r| r.name())
        .collect()
}

/// The ports of one connection to a pipeline.
struct Ports {
    watchdog: PassiveSubscriber<WatchdogStatus>,
    plc: PassiveSubscriber<PlcStatus>,
    heartbeats: PassiveSubscriber<StageHeartbeat>,
    commands: PassiveSubscriber<ActuatorCommand>,
    approved: PassiveSubscriber<ApprovedSetpoint>,
    command_service: SampleService<OperatorCommand>,
    command: Option<SamplePublisher<OperatorCommand>>,
    renew_at: Option<Instant>,
    estop: SamplePublisher<OperatorCommand>,
}

impl Ports {
    /// Open every port of the pipeline at once, or none (never creating a service).
    fn open(node: &Node<Ipc>, scope: ServiceScope<'_>) -> Result<Self, PortError> {
        let now = Duration::ZERO;
        let command_service = SampleService::<OperatorCommand>::open_waiting(node, scope, now)?;
        Ok(Self {
            watchdog: SampleService::<WatchdogStatus>::open_waiting(node, scope, now)?
                .passive_subscriber()?,
            plc: SampleService::<PlcStatus>::open_waiting(node, scope, now)?
                .passive_subscriber()?,
            heartbeats: SampleService::<StageHeartbeat>::open_waiting(node, scope, now)?
                .passive_subscriber()?,
            commands: SampleService::<ActuatorCommand>::open_waiting(node, scope, now)?
                .passive_subscriber()?,
            approved: SampleService::<ApprovedSetpoint>::open_waiting(node, scope, now)?
                .passive_subscriber()?,
            command: Some(command_service.publisher()?),
            command_service,
            renew_at: None,
            estop: SampleService::<OperatorCommand>::open_waiting_as(
                node,
                scope,
                OPERATOR_ESTOP,
                now,
            )?
            .publisher()?,
        })
    }

    /// Drain every buffer into the model.
    fn drain(&mut self, model: &mut Model, now_ns: u64) -> Result<(), PortError> {
        if let Some(status) = self.watchdog.receive_latest()? {
            model.on_watchdog(status, now_ns);
        }
        if let Some(status) = self.plc.receive_latest()? {
            model.plc = Some(status);
        }
        while let Some(beat) = self.heartbeats.receive()? {
            model.on_heartbeat(beat, now_ns);
        }
        if let Some(command) = self.commands.receive_latest()? {
            model.tilt_rad = Some((command.pose.roll_rad, command.pose.pitch_rad));
        }
        if let Some(setpoint) = self.approved.receive_latest()? {
            model.approved_stroke_m = Some(setpoint.stroke_m);
        }
        Ok(())
    }

    /// Send a command: an e-stop on its own service, the others on `operator_command`.
    fn send(&mut self, kind: OperatorCommandKind, now: Instant) -> Result<(), String> {
        let sample = OperatorCommand {
            header: SampleHeader::for_sample::<OperatorCommand>(0, monotonic_ns()),
            command: kind.code(),
            reserved: 0,
        };
        let publisher = if kind == OperatorCommandKind::EStop {
            &mut self.estop
        } else {
            self.renew_at = Some(now + RENEW_AFTER);
            self.command
                .as_mut()
                .ok_or("no command publisher (see the line above)")?
        };
        publisher
            .publish(sample)
            .map(|_| ())
            .map_err(|e| e.to_string())
    }

    /// Replace the command publisher once its last sample is surely taken.
    fn renew(&mut self, now: Instant) -> Result<(), PortError> {
        if self.command.is_some() && self.renew_at.is_none_or(|t| now < t) {
            return Ok(());
        }
        self.command = None;
        self.command = Some(self.command_service.publisher()?);
        self.renew_at = None;
        Ok(())
    }
}

/// The console: the model, the connection and what the screen says about it.
struct Console<'a> {
    node: &'a Node<Ipc>,
    config: &'a Config,
    model: Model,
    ports: Option<Ports>,
    next_try: Instant,
    /// Why the last attempt to open the pipeline or use its ports failed (other than the
    /// services not existing).
    port_error: Option<String>,
    rejection_names: Vec<&'static str>,
}

impl<'a> Console<'a> {
    fn new(node: &'a Node<Ipc>, config: &'a Config) -> Self {
        Self {
            node,
            config,
            model: Model::new(model::Limits::of(config), monotonic_ns()),
            ports: None,
            next_try: Instant::now(),
            port_error: None,
            rejection_names: rejection_names(),
        }
    }

    fn prefix(&self) -> &str {
        &self.config.pipeline.service_prefix
    }

    fn run(
        &mut self,
        terminal: &mut DefaultTerminal,
        shutdown: &ShutdownFlag,
    ) -> anyhow::Result<()> {
        loop {
            let frame_start = Instant::now();
            self.poll_pipeline(frame_start);
            terminal.draw(|frame| self.draw(frame))?;
            let deadline = frame_start + FRAME;
            loop {
                if shutdown.requested() {
                    return Ok(());
                }
                let now = Instant::now();
                if now >= deadline || !event::poll(deadline - now)? {
                    break;
                }
                if let Event::Key(key) = event::read()? {
                    if key.kind == KeyEventKind::Release {
                        continue;
                    }
                    match model::action_for(key.code, key.modifiers) {
                        Some(Action::Quit) => return Ok(()),
                        Some(Action::Send(kind)) => {
                            self.send(kind);
                            // Show the banner at once.
                            break;
                        }
                        None => {}
                    }
                }
            }
        }
    }

    /// (Re)open the pipeline when due, drain its ports, let go of it when it went quiet.
    fn poll_pipeline(&mut self, now: Instant) {
        let now_ns = monotonic_ns();
        if self.ports.is_none() && now >= self.next_try {
            self.next_try = now + RETRY;
            match Ports::open(self.node, ServiceScope::of(&self.config.pipeline)) {
                Ok(ports) => {
                    self.ports = Some(ports);
                    self.port_error = None;
                    self.model.forget_pipeline(now_ns);
                }
                Err(err) if err.action == "no such service" => self.port_error = None,
                Err(err) => self.port_error = Some(err.to_string()),
            }
        }
        let used = match &mut self.ports {
            Some(ports) => Some(
                ports
                    .drain(&mut self.model, now_ns)
                    .and_then(|()| ports.renew(now)),
            ),
            None => None,
        };
        match used {
            Some(Err(err)) => {
                self.port_error = Some(err.to_string());
                self.disconnect(now, now_ns);
            }
            Some(Ok(())) if self.model.pipeline_stale(now_ns) => self.disconnect(now, now_ns),
            _ => {}
        }
        self.model.sample_history(now_ns);
    }

    fn disconnect(&mut self, now: Instant, now_ns: u64) {
        self.ports = None;
        self.model.forget_pipeline(now_ns);
        self.next_try = now + RETRY;
    }

    fn send(&mut self, kind: OperatorCommandKind) {
        let sent = match &mut self.ports {
            Some(ports) => ports.send(kind, Instant::now()),
            None => Err("no pipeline".to_string()),
        };
        let unix_s = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        self.model.banner = Some(model::banner_for(
            kind,
            sent.as_ref().map(|_| ()).map_err(String::as_str),
            &model::hms_utc(unix_s),
        ));
    }

    fn connected(&self) -> bool {
        self.ports.is_some() && self.model.watchdog.is_some()
    }

    fn draw(&self, frame: &mut Frame<'_>) {
        let actuators = self.model.limits.actuators as u16;
        let [title, banner, top, middle, gauges, sparks, help] = Layout::vertical([
            Constraint::Length(1),
            Constraint::Length(1),
            Constraint::Length(8),
            Constraint::Length(9),
            Constraint::Length(actuators.max(2) + 2),
            Constraint::Min(3),
            Constraint::Length(1),
        ])
        .areas(frame.area());
        self.draw_title(frame, title);
        self.draw_banner(frame, banner);
        let [safety, plc] =
            Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(top);
        self.draw_safety(frame, safety);
        self.draw_plc(frame, plc);
        let [counts, stages] =
            Layout::horizontal([Constraint::Percentage(45), Constraint::Percentage(55)])
                .areas(middle);
        self.draw_counts(frame, counts);
        self.draw_stages(frame, stages);
        let [strokes, tilt] =
            Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)])
                .areas(gauges);
        self.draw_strokes(frame, strokes);
        self.draw_tilt(frame, tilt);
        self.draw_sparklines(frame, sparks);
        frame.render_widget(
            Paragraph::new(Line::from(vec![
                Span::styled(" keys: ", Style::new().add_modifier(Modifier::BOLD)),
                Span::raw(model::KEY_HELP),
            ])),
            help,
        );
    }

    fn draw_title(&self, frame: &mut Frame<'_>, area: Rect) {
        let link = if self.connected() {
            Span::styled("connected", Style::new().fg(Color::Green))
        } else {
            Span::styled(
                format!("no pipeline (waiting for {})", self.prefix()),
                Style::new().fg(Color::Black).bg(Color::Yellow),
            )
        };
        let mut spans = vec![
            Span::styled(" EFDS operator ", Style::new().add_modifier(Modifier::BOLD)),
            Span::raw(format!(" prefix {}   ", self.prefix())),
            link,
        ];
        if let Some(err) = &self.port_error {
            spans.push(Span::styled(
                format!("   {err}"),
                Style::new().fg(Color::Red),
            ));
        }
        frame.render_widget(Paragraph::new(Line::from(spans)), area);
    }

    fn draw_banner(&self, frame: &mut Frame<'_>, area: Rect) {
        let Some(banner) = &self.model.banner else {
            return;
        };
        let style = match (banner.estop, banner.failed) {
            (_, true) => Style::new().fg(Color::White).bg(Color::Red),
            (true, false) => Style::new()
                .fg(Color::White)
                .bg(Color::Red)
                .add_modifier(Modifier::BOLD),
            (false, false) => Style::new().fg(Color::Black).bg(Color::Cyan),
        };
        frame.render_widget(
            Paragraph::new(Span::styled(format!(" {} ", banner.text), style)),
            area,
        );
    }

    fn draw_safety(&self, frame: &mut Frame<'_>, area: Rect) {
        let block = Block::default().borders(Borders::ALL).title(" Watchdog ");
        let lines = match self.model.watchdog {
            None => vec![Line::raw("watchdog: -")],
            Some((w, _)) => {
                let state = model::watchdog_state_name(w.state);
                let mut lines = vec![
                    Line::from(vec![
                        Span::raw("watchdog: "),
                        Span::styled(state, state_style(WatchdogState::from_code(w.state))),
                        Span::raw(format!(
                            "   (from {})",
                            model::watchdog_state_name(w.previous_state)
                        )),
                    ]),
                    Line::raw(format!(
                        "reason of the last transition: {}",
                        model::reason_name(w.reason)
                    )),
                ];
                if let Some(limit) = model::fault_limit_name(w.fault_limit) {
                    lines.push(Line::styled(
                        format!("fault limit: {limit}"),
                        Style::new().fg(Color::Red),
                    ));
                }
                if let Some(refusal) = model::start_refusal_name(w.start_refusal) {
                    lines.push(Line::styled(
                        format!("start refused: {refusal}"),
                        Style::new().fg(Color::Yellow),
                    ));
                }
                lines.push(Line::raw(format!(
                    "transitions {}   commands {}   operator dropped {}",
                    w.transitions, w.commands_received, w.operator_commands_dropped
                )));
                lines
            }
        };
        frame.render_widget(Paragraph::new(lines).block(block), area);
    }

    fn draw_plc(&self, frame: &mut Frame<'_>, area: Rect) {
        let block = Block::default().borders(Borders::ALL).title(" PLC link ");
        let lines = match self.model.plc {
            None => vec![Line::raw("plc: -")],
            Some(p) => vec![
                Line::raw(format!(
                    "plc: {}   link: {}   fault bits {:#x}",
                    model::plc_state_name(p.plc_state),
                    model::link_state_name(p.link_state),
                    p.fault_bits
                )),
                Line::raw(format!(
                    "e2e p50 {}  p99 {}  max {} µs (last report)",
                    model::us_value(p.e2e_latency_p50_ns),
                    model::us_value(p.e2e_latency_p99_ns),
                    model::us_value(p.e2e_latency_max_ns)
                )),
                Line::raw(format!(
                    "e2e since start p99.9 {}  max {} µs",
                    model::us_value(p.e2e_total_p999_ns),
                    model::us_value(p.e2e_total_max_ns)
                )),
                Line::raw(format!(
                    "sent {}  rejected {}  send misses {}  errors {}",
                    p.datagrams_sent, p.setpoints_rejected, p.send_deadline_misses, p.send_errors
                )),
                Line::raw(format!(
                    "status in {}  malformed {}  foreign {}  out of order {}",
                    p.status_received, p.status_malformed, p.status_foreign, p.status_out_of_order
                )),
            ],
        };
        frame.render_widget(Paragraph::new(lines).block(block), area);
    }

    fn draw_counts(&self, frame: &mut Frame<'_>, area: Rect) {
        let block = Block::default()
            .borders(Borders::ALL)
            .title(" Limit hits (watchdog) / refusals (plc-udp) ");
        // Only the kinds with hits (all of them are counted; most stay 0).
        let counts = |rows: Vec<(&'static str, u64)>| -> Vec<Span<'static>> {
            let hit: Vec<Span<'static>> = rows
                .into_iter()
                .filter(|(_, n)| *n > 0)
                .flat_map(|(name, n)| {
                    [
                        Span::styled(
                            format!("{name} {n}"),
                            Style::new().fg(Color::Red).add_modifier(Modifier::BOLD),
                        ),
                        Span::raw("  "),
                    ]
                })
                .collect();
            if hit.is_empty() {
                vec![Span::styled("none", Style::new().fg(Color::Green))]
            } else {
                hit
            }
        };
        let mut hits = vec![Span::styled(
            "hits: ",
            Style::new().add_modifier(Modifier::BOLD),
        )];
        hits.extend(counts(self.model.limit_hits()));
        let mut refused = vec![Span::styled(
            "plc-udp refused: ",
            Style::new().add_modifier(Modifier::BOLD),
        )];
        refused.extend(counts(self.model.plc_rejections(&self.rejection_names)));
        frame.render_widget(
            Paragraph::new(vec![Line::from(hits), Line::from(refused)])
                .wrap(Wrap { trim: true })
                .block(block),
            area,
        );
    }

    fn draw_stages(&self, frame: &mut Frame<'_>, area: Rect) {
        let now_ns = monotonic_ns();
        let header = Row::new([
            "stage", "loops", "misses", "loop p99", "loop max", "pid", "cpu",
        ])
        .style(Style::new().add_modifier(Modifier::BOLD));
        let rows: Vec<Row<'_>> = StageId::ALL
            .iter()
            .map(|stage| {
                let slot = stage.code() as usize;
                let name = TableCell::from(stage.as_str());
                match self.model.stages.get(slot).copied().flatten() {
                    None => Row::new([name, TableCell::from("-")]),
                    Some(seen) => {
                        let b = seen.beat;
                        let style = if self.model.stage_stale(slot, now_ns) {
                            Style::new().fg(Color::DarkGray)
                        } else if b.deadline_misses > 0 {
                            Style::new().fg(Color::Yellow)
                        } else {
                            Style::new()
                        };
                        Row::new([
                            name,
                            TableCell::from(b.loops.to_string()),
                            TableCell::from(b.deadline_misses.to_string()),
                            TableCell::from(model::us(b.loop_time_p99_ns)),
                            TableCell::from(model::us(b.loop_time_max_ns)),
                            TableCell::from(b.pid.to_string()),
                            TableCell::from(b.cpu.to_string()),
                        ])
                        .style(style)
                    }
                }
            })
            .collect();
        let widths = [
            Constraint::Length(9),
            Constraint::Length(9),
            Constraint::Length(7),
            Constraint::Length(11),
            Constraint::Length(11),
            Constraint::Length(8),
            Constraint::Length(4),
        ];
        frame.render_widget(
            Table::new(rows, widths).header(header).block(
                Block::default()
                    .borders(Borders::ALL)
                    .title(" Stages (heartbeats) "),
            ),
            area,
        );
    }

    fn draw_strokes(&self, frame: &mut Frame<'_>, area: Rect) {
        let l = self.model.limits;
        let block = Block::default().borders(Borders::ALL).title(format!(
            " Strokes (PLC actual) {:.3}…{:.3} m, margin {:.0} mm ",
            l.stroke_min_m,
            l.stroke_max_m,
            l.stroke_margin_m * 1e3
        ));
        let inner = block.inner(area);
        frame.render_widget(block, area);
        let label_w = 12usize;
        let tail_w = 16usize;
        let bar_w = (inner.width as usize)
            .saturating_sub(label_w + tail_w)
            .max(1);
        let lines: Vec<Line<'_>> = (0..l.actuators.min(MAX_ACTUATORS))
            .map(|i| {
                let actual = self.model.plc.map(|p| p.actual_stroke_m[i]);
                let approved = self.model.approved_stroke_m.map(|s| s[i]);
                let mut spans = vec![Span::raw(format!(
                    "{:<label_w$}",
                    format!("A{} {}", i + 1, metres(actual))
                ))];
                match actual {
                    Some(s) => spans.extend(bar_spans(bar_w, &l.stroke_gauge(s))),
                    None => spans.push(Span::raw(" ".repeat(bar_w))),
                }
                spans.push(Span::raw(format!(" appr. {}", metres(approved))));
                Line::from(spans)
            })
            .collect();
        frame.render_widget(Paragraph::new(lines), inner);
    }

    fn draw_tilt(&self, frame: &mut Frame<'_>, area: Rect) {
        let l = self.model.limits;
        let block = Block::default().borders(Borders::ALL).title(format!(
            " Tilt (IK command) ±{:.1}° ",
            l.max_tilt_rad.to_degrees()
        ));
        let inner = block.inner(area);
        frame.render_widget(block, area);
        let label_w = 14usize;
        let bar_w = (inner.width as usize).saturating_sub(label_w).max(1);
        let lines: Vec<Line<'_>> = [("roll", 0), ("pitch", 1)]
            .into_iter()
            .map(|(name, k)| {
                let angle = self.model.tilt_rad.map(|t| if k == 0 { t.0 } else { t.1 });
                let text = angle.map_or("-".to_string(), |a| format!("{:+.2}°", a.to_degrees()));
                let mut spans = vec![Span::raw(format!("{:<label_w$}", format!("{name} {text}")))];
                match angle {
                    Some(a) => spans.extend(bar_spans(bar_w, &l.tilt_gauge(a))),
                    None => spans.push(Span::raw(" ".repeat(bar_w))),
                }
                Line::from(spans)
            })
            .collect();
        frame.render_widget(Paragraph::new(lines), inner);
    }

    fn draw_sparklines(&self, frame: &mut Frame<'_>, area: Rect) {
        let [e2e, tilt] =
            Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)])
                .areas(area);
        let last = |h: &std::collections::VecDeque<u64>| h.back().copied().unwrap_or(0);
        let width = |r: Rect| r.width.saturating_sub(2) as usize;
        let tail = |h: &std::collections::VecDeque<u64>, w: usize| -> Vec<u64> {
            h.iter().skip(h.len().saturating_sub(w)).copied().collect()
        };
        let e2e_data = tail(&self.model.e2e_p99_us, width(e2e));
        frame.render_widget(
            Sparkline::default()
                .block(Block::default().borders(Borders::ALL).title(format!(
                    " e2e p99, µs (now {}) ",
                    last(&self.model.e2e_p99_us)
                )))
                .data(&e2e_data)
                .style(Style::new().fg(Color::Cyan)),
            e2e,
        );
        let max_cdeg = (self.model.limits.max_tilt_rad.to_degrees() * 100.0).max(1.0) as u64;
        let tilt_data = tail(&self.model.tilt_cdeg, width(tilt));
        frame.render_widget(
            Sparkline::default()
                .block(Block::default().borders(Borders::ALL).title(format!(
                    " max(|roll|, |pitch|), 0..{:.1}° (now {:.2}°) ",
                    max_cdeg as f64 / 100.0,
                    last(&self.model.tilt_cdeg) as f64 / 100.0
                )))
                .data(&tilt_data)
                .max(max_cdeg)
                .style(Style::new().fg(Color::Magenta)),
            tilt,
        );
    }
}

fn metres(value: Option<f64>) -> String {
    value.map_or("-".to_string(), |v| format!("{v:.4}"))
}

fn state_style(state: Option<WatchdogState>) -> Style {
    let colour = match state {
        Some(WatchdogState::Active | WatchdogState::SoftStart) => Color::Green,
        Some(WatchdogState::Parked | WatchdogState::Parking) => Color::Cyan,
        Some(WatchdogState::Stopped) => Color::Yellow,
        Some(WatchdogState::Fault | WatchdogState::EStop) | None => Color::Red,
    };
    Style::new().fg(colour).add_modifier(Modifier::BOLD)
}

/// A gauge bar as styled spans: the margin band red, the fill by zone, the value's cell
/// bold.
fn bar_spans(width: usize, gauge: &Gauge) -> Vec<Span<'static>> {
    let fill = match gauge.zone {
        Zone::Ok => Color::Green,
        Zone::Margin => Color::Yellow,
        Zone::Outside => Color::Red,
    };
    model::bar_cells(width, gauge)
        .into_iter()
        .map(|cell| match cell {
            Cell::Empty => Span::styled("·", Style::new().fg(Color::DarkGray)),
            Cell::Fill => Span::styled("■", Style::new().fg(fill)),
            Cell::Band => Span::styled("░", Style::new().fg(Color::Red)),
            Cell::BandFill => Span::styled("▓", Style::new().fg(Color::Red)),
            Cell::Marker => Span::styled("█", Style::new().fg(fill).add_modifier(Modifier::BOLD)),
        })
        .collect()
}
