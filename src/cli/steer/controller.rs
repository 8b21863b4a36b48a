//! `gridmap controller`: one JSON line per tracked frame, on stdin/stdout or on a TCP
//! socket (clients served at once, up to a bound; idle ones closed; lines capped).

use super::*;

/// One request of the controller's protocol.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Request {
    positions_um: Vec<f64>,
    targets_um: Vec<f64>,
    #[serde(default)]
    modes: Option<u32>,
    #[serde(default)]
    policy: Option<Policy>,
    #[serde(default)]
    id: Option<serde_json::Value>,
}

#[derive(Serialize)]
struct Reply<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    id: Option<&'a serde_json::Value>,
    /// The mode to play for this step (null: silence), from the duty-cycle accumulator.
    mode: Option<u32>,
    weights: &'a [f64],
    speed_um_s: f64,
    margin: Option<f64>,
    /// The margin is a bound toward zero (the test stops once sure): a lower bound for a
    /// locally controllable state, an upper bound for one that is not.
    margin_is_bound: bool,
    /// The verdict at the seen state (for two particles `gridmap hull`'s test).
    class: Option<gridmap::kernels::class::Class>,
    controllable: bool,
    /// The speed available in every direction, um/s (two particles; null for more): the
    /// physical number to threshold on, where `margin` is on unit vectors.
    authority_um_s: Option<f64>,
    rule: gridmap::steer::policy::Rule,
    /// How long to play the weights before asking again, s: --step, or from the physics of
    /// the modes played (--step auto).
    step_s: f64,
    /// How long each mode plays before the next (the multiplexer's sub-step), s.
    substep_s: f64,
}

/// The controller's state: one controller (and multiplexer) per mode count asked for.
struct Server {
    model: Model,
    policy: Policy,
    objective: Objective,
    timing: Timing,
    per_n: BTreeMap<usize, (Controller, Multiplexer)>,
}

impl Server {
    fn answer(&mut self, line: &str) -> String {
        match self.try_answer(line) {
            Ok(text) => text,
            Err(why) => serde_json::json!({ "error": why }).to_string(),
        }
    }

    fn try_answer(&mut self, line: &str) -> Result<String, String> {
        let req: Request = serde_json::from_str(line.trim()).map_err(|e| format!("bad request: {e}"))?;
        let p = self.model.particles();
        let h = self.model.height_um();
        for (name, v) in [("positions_um", &req.positions_um), ("targets_um", &req.targets_um)] {
            if v.len() != p {
                return Err(format!(
                    "{name} has {} values; the controller steers {p} particles",
                    v.len()
                ));
            }
            // The walls are refused, as `steer` and `hull` refuse them (strictly inside).
            if let Some(bad) = v.iter().find(|x| !(x.is_finite() && **x > 0.0 && **x < h)) {
                return Err(format!(
                    "{name} holds {bad}, not a position strictly inside the channel (between the walls 0 and {h} um)"
                ));
            }
        }
        let all = self.model.modes().len();
        let n = match req.modes {
            None => all,
            Some(k) if k >= 1 && k as usize <= all => k as usize,
            Some(k) => return Err(format!("modes {k}: the controller holds modes 1..{all}")),
        };
        let (model, policy, timing, objective) = (&self.model, self.policy, self.timing, self.objective);
        let (controller, mux) = self.per_n.entry(n).or_insert_with(|| {
            (
                Controller::new(model.first(n), policy, timing).with_objective(objective),
                Multiplexer::new(),
            )
        });
        let d = controller.decide(&req.positions_um, &req.targets_um, req.policy);
        let mode = mux.next(&d.weights).map(|j| controller.model.modes()[j]);
        let reply = Reply {
            id: req.id.as_ref(),
            mode,
            weights: &d.weights,
            speed_um_s: d.speed_um_s,
            margin: d.margin.is_finite().then_some(d.margin),
            margin_is_bound: d.margin_is_bound,
            class: d.class,
            controllable: d.controllable,
            authority_um_s: d.authority_um_s,
            rule: d.rule,
            step_s: d.step_s,
            substep_s: d.substep_s,
        };
        serde_json::to_string(&reply).map_err(|e| e.to_string())
    }

    /// A server with the same model and settings and no state of its own (another client's).
    fn fresh(&self) -> Server {
        Server {
            model: self.model.clone(),
            policy: self.policy,
            objective: self.objective,
            timing: self.timing,
            per_n: BTreeMap::new(),
        }
    }

    /// Answers every line of `input` on `output`, one reply per line, flushed each time. A
    /// line longer than [`MAX_LINE_BYTES`] gets an error reply; then, with `skip_long`, its
    /// rest is dropped and serving goes on, else serving ends (a socket is closed).
    fn serve(&mut self, mut input: impl BufRead, output: &mut impl Write, skip_long: bool) -> std::io::Result<u64> {
        let mut count = 0;
        let mut line = Vec::new();
        loop {
            match read_line_capped(&mut input, &mut line, MAX_LINE_BYTES, skip_long)? {
                LineRead::End => return Ok(count),
                LineRead::TooLong => {
                    let why = format!("bad request: a line may hold at most {MAX_LINE_BYTES} bytes (1 MB)");
                    writeln!(output, "{}", serde_json::json!({ "error": why }))?;
                    output.flush()?;
                    if !skip_long {
                        return Ok(count);
                    }
                }
                LineRead::Line => {
                    let reply = match std::str::from_utf8(&line) {
                        Ok(text) => self.answer(text),
                        Err(_) => serde_json::json!({ "error": "bad request: not UTF-8" }).to_string(),
                    };
                    writeln!(output, "{reply}")?;
                    output.flush()?;
                    count += 1;
                }
            }
        }
    }
}

/// The longest request line the controller reads, bytes (1 MB): a client cannot grow the
/// process by sending no newline.
const MAX_LINE_BYTES: usize = 1 << 20;

enum LineRead {
    /// A line is in the buffer (without its newline).
    Line,
    /// The line was longer than the cap (its rest dropped up to the newline where asked).
    TooLong,
    /// End of input.
    End,
}

/// Reads one line into `line`, holding at most `cap` bytes of it.
fn read_line_capped(
    input: &mut impl BufRead,
    line: &mut Vec<u8>,
    cap: usize,
    skip_rest: bool,
) -> std::io::Result<LineRead> {
    line.clear();
    let mut too_long = false;
    loop {
        let chunk = match input.fill_buf() {
            Ok(c) => c,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if chunk.is_empty() {
            return Ok(if too_long {
                LineRead::TooLong
            } else if line.is_empty() {
                LineRead::End
            } else {
                LineRead::Line
            });
        }
        let newline = chunk.iter().position(|&b| b == b'\n');
        let take = newline.unwrap_or(chunk.len());
        if !too_long {
            if line.len() + take > cap {
                too_long = true;
                line.clear();
            } else {
                line.extend_from_slice(&chunk[..take]);
            }
        }
        input.consume(take + newline.is_some() as usize);
        if newline.is_some() || (too_long && !skip_rest) {
            return Ok(if too_long { LineRead::TooLong } else { LineRead::Line });
        }
    }
}

/// A line on stderr that is dropped, not a panic, where stderr is closed (a client that read
/// the "listening on" line and went away).
macro_rules! note {
    ($($arg:tt)*) => {{
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

/// One client of `--listen`: served until it closes, stays silent for the idle timeout, or
/// sends an over-long line.
fn serve_client(mut server: Server, stream: std::net::TcpStream, idle: std::time::Duration) {
    let _ = stream.set_nodelay(true);
    let _ = stream.set_read_timeout(Some(idle));
    let _ = stream.set_write_timeout(Some(idle));
    let reader = match stream.try_clone() {
        Ok(r) => std::io::BufReader::new(r),
        Err(e) => {
            note!("note: a connection failed: {e}");
            return;
        }
    };
    let mut writer = std::io::BufWriter::new(stream);
    match server.serve(reader, &mut writer, false) {
        Ok(_) => {}
        Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {
            let why = format!("idle for {} s: connection closed", idle.as_secs_f64());
            let _ = writeln!(writer, "{}", serde_json::json!({ "error": why }));
            let _ = writer.flush();
        }
        Err(e) => note!("note: the connection ended: {e}"),
    }
}

pub fn controller_command(args: &ControllerArgs) -> Result<(), AppError> {
    let policy = one_policy(&args.control)?;
    let modes = first_modes("--modes", args.modes)?;
    let physics = args
        .control
        .physics
        .physics(args.particles as usize, modes.len(), Contrast::AnySign)?;
    let model = model_of(&args.control.field, &physics, &modes)?;
    let mut server = Server {
        model,
        policy,
        objective: args.control.objective,
        timing: Timing {
            step_s: args.control.step.0,
            substep_s: None,
        },
        per_n: BTreeMap::new(),
    };
    let Some(address) = &args.listen else {
        let stdin = std::io::stdin();
        server
            .serve(stdin.lock(), &mut std::io::stdout().lock(), true)
            .map_err(AppError::Stdout)?;
        return Ok(());
    };
    let listener = std::net::TcpListener::bind(address)
        .map_err(|e| usage("--listen", address, format!("cannot listen there: {e}")))?;
    let local = listener.local_addr().map_err(|e| AppError::Failed(e.to_string()))?;
    // The first line is what clients parse: "listening on ADDRESS".
    eprintln!("listening on {local}");
    // Later notes must not take the server down where nobody reads stderr any more.
    note!(
        "note: at most {} clients at once; one silent for {} s is closed",
        args.max_clients,
        args.idle_timeout
    );
    let idle = std::time::Duration::from_secs_f64(args.idle_timeout);
    let active = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let mut clients: Vec<std::thread::JoinHandle<()>> = Vec::new();
    let mut served = 0u64;
    for stream in listener.incoming() {
        let mut stream = match stream {
            Ok(s) => s,
            Err(e) => {
                note!("note: a connection failed: {e}");
                continue;
            }
        };
        clients.retain(|c| !c.is_finished());
        if active.load(std::sync::atomic::Ordering::SeqCst) >= args.max_clients as usize {
            let why = format!("busy: {} clients are served already; try again later", args.max_clients);
            let _ = writeln!(stream, "{}", serde_json::json!({ "error": why }));
        } else {
            active.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            let (client, active) = (server.fresh(), active.clone());
            clients.push(std::thread::spawn(move || {
                serve_client(client, stream, idle);
                active.fetch_sub(1, std::sync::atomic::Ordering::SeqCst);
            }));
        }
        served += 1;
        if args.connections.is_some_and(|k| served >= k) {
            break;
        }
    }
    for client in clients {
        let _ = client.join();
    }
    Ok(())
}
