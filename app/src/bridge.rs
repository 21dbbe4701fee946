//! The bridge to a robot (Li et al. 2018: speech → text → UDP → the robot's
//! playback): command lines arrive as UDP datagrams and as lines appended to
//! a watched text file (the paper's "typing commands in a text file"); each
//! runs through the studio's command language on a headless studio; the
//! sender gets a status line back; after a `write`, the joint trajectory
//! that writes the composition (the arm's IK on its page) goes to the
//! configured destination as JSON lines, one datagram per sample:
//! `{"time", "name": [S0…W2], "position": [rad], "pen_down"}` — shaped like
//! `sensor_msgs/JointState`.
//!
//! Bounded: at most [`QUEUE`] commands wait (a datagram beyond them is
//! answered "queue full", and nothing else is lost), and at most
//! [`RATE`] run a second; a datagram that is not UTF-8 text, an unknown
//! command or one that fails is answered with its error and changes
//! nothing.

use std::collections::VecDeque;
use std::io::{Read, Seek, SeekFrom};
use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use lfd_core::arm::JOINT_NAMES;

pub use crate::mcap_out::{joint_samples, JointSample};

use crate::error::AppError;
use crate::state::Studio;

/// Commands that may wait to run.
pub const QUEUE: usize = 64;
/// Commands run per second, at most.
pub const RATE: f64 = 20.0;
/// Trajectory datagrams sent back to back before a millisecond's pause.
const BURST: usize = 32;
/// The largest datagram read (a command line is far shorter).
const DATAGRAM: usize = 8192;

/// Where the bridge listens and sends.
#[derive(Clone, Debug)]
pub struct BridgeConfig {
    pub listen: SocketAddr,
    /// Where the joint trajectories go (none: not sent).
    pub send: Option<SocketAddr>,
    /// A text file whose appended lines are commands.
    pub watch: Option<PathBuf>,
}

/// Where a command came from (and where its status line goes).
#[derive(Clone, Debug, PartialEq)]
enum Source {
    Udp(SocketAddr),
    File,
}

/// A bound bridge: its socket, its studio, its queue.
pub struct Bridge {
    socket: UdpSocket,
    config: BridgeConfig,
    studio: Studio,
    queue: VecDeque<(Source, String)>,
    /// Bytes of the watched file already read.
    watched: u64,
    tokens: f64,
    last_refill: Instant,
    /// What the bridge did, line by line (printed by the CLI).
    pub log: Vec<String>,
}

impl Bridge {
    /// Binds the UDP socket; `studio` runs the commands.
    pub fn bind(config: BridgeConfig, studio: Studio) -> Result<Self, AppError> {
        let socket = UdpSocket::bind(config.listen)
            .map_err(|e| AppError::io("cannot listen on", &config.listen.to_string(), e))?;
        socket
            .set_read_timeout(Some(Duration::from_millis(20)))
            .map_err(|e| AppError::io("cannot configure", &config.listen.to_string(), e))?;
        // Lines already in the watched file are history, not commands.
        let watched = config
            .watch
            .as_ref()
            .and_then(|p| std::fs::metadata(p).ok())
            .map_or(0, |m| m.len());
        Ok(Self {
            socket,
            config,
            studio,
            queue: VecDeque::new(),
            watched,
            tokens: RATE,
            last_refill: Instant::now(),
            log: Vec::new(),
        })
    }

    /// The address it listens on (the port the system chose for `:0`).
    pub fn local_addr(&self) -> Result<SocketAddr, AppError> {
        self.socket
            .local_addr()
            .map_err(|e| AppError::io("cannot read the address of", "the bridge", e))
    }

    /// Serves until `stop` is set.
    pub fn run(&mut self, stop: &AtomicBool) {
        while !stop.load(Ordering::Relaxed) {
            self.poll();
        }
    }

    /// One round: reads what arrived (datagrams, new lines of the watched
    /// file), then runs the commands the rate allows.
    pub fn poll(&mut self) {
        let mut buffer = [0u8; DATAGRAM];
        // The first datagram waits up to the read timeout; the rest of what
        // is queued on the socket is taken without waiting.
        let mut received = self.socket.recv_from(&mut buffer);
        let _ = self.socket.set_nonblocking(true);
        while let Ok((n, from)) = received {
            match std::str::from_utf8(&buffer[..n]) {
                Ok(text) => {
                    for line in text.lines().filter(|l| !l.trim().is_empty()) {
                        self.enqueue(Source::Udp(from), line.to_owned());
                    }
                }
                Err(e) => self.reply(
                    &Source::Udp(from),
                    &format!("error: the datagram is not UTF-8 text ({e}); nothing was run"),
                ),
            }
            received = self.socket.recv_from(&mut buffer);
        }
        let _ = self.socket.set_nonblocking(false);
        self.read_watched();
        let now = Instant::now();
        self.tokens = (self.tokens + RATE * (now - self.last_refill).as_secs_f64()).min(RATE);
        self.last_refill = now;
        while self.tokens >= 1.0 {
            let Some((source, line)) = self.queue.pop_front() else {
                break;
            };
            self.tokens -= 1.0;
            self.execute(&source, &line);
        }
    }

    fn enqueue(&mut self, source: Source, line: String) {
        if self.queue.len() >= QUEUE {
            self.reply(
                &source,
                &format!("error: queue full ({QUEUE} commands waiting): `{line}` was not run; send it again"),
            );
            return;
        }
        self.queue.push_back((source, line));
    }

    /// New complete lines of the watched file.
    fn read_watched(&mut self) {
        let Some(path) = self.config.watch.clone() else {
            return;
        };
        let Ok(mut file) = std::fs::File::open(&path) else {
            return;
        };
        let length = file.metadata().map_or(0, |m| m.len());
        if length < self.watched {
            // Truncated or replaced: read it from the start.
            self.watched = 0;
        }
        if length == self.watched || file.seek(SeekFrom::Start(self.watched)).is_err() {
            return;
        }
        let mut text = String::new();
        if file.read_to_string(&mut text).is_err() {
            self.log
                .push(format!("{}: not UTF-8 text; skipped", path.display()));
            self.watched = length;
            return;
        }
        // Only whole lines: a line being typed waits for its newline.
        let Some(end) = text.rfind('\n') else {
            return;
        };
        self.watched += end as u64 + 1;
        for line in text[..end].lines().filter(|l| !l.trim().is_empty()) {
            self.enqueue(Source::File, line.to_owned());
        }
    }

    fn reply(&mut self, source: &Source, status: &str) {
        self.log.push(format!("{source:?}: {status}"));
        if let Source::Udp(to) = source {
            let _ = self.socket.send_to(status.as_bytes(), to);
        }
    }

    /// Runs one command line; answers its status; after a `write`, sends
    /// the trajectory.
    fn execute(&mut self, source: &Source, line: &str) {
        let command = match lfd_core::command::parse(line) {
            Ok(Some(command)) => command,
            Ok(None) => return,
            Err(e) => {
                self.reply(source, &format!("error: `{}`: {e}", line.trim()));
                return;
            }
        };
        let result = self.studio.run_command(&command);
        self.studio.update_derived();
        let status = match result {
            Ok(said) => said,
            Err(e) => {
                self.reply(source, &format!("error: {e}"));
                return;
            }
        };
        if !matches!(command, lfd_core::command::Command::Write(_)) {
            self.reply(source, &format!("ok: {status}"));
            return;
        }
        match self.trajectory() {
            Ok(lines) => {
                // The status first (the sender learns how many samples
                // come), then the samples, paced.
                let Some(to) = self.config.send else {
                    let n = lines.len();
                    self.reply(source, &format!("ok: {status}; {n} samples (no --send)"));
                    return;
                };
                self.reply(
                    source,
                    &format!("ok: {status}; sending {} samples to {to}", lines.len()),
                );
                for (i, l) in lines.iter().enumerate() {
                    let _ = self.socket.send_to(l.as_bytes(), to);
                    // Paced, so a receiver's socket buffer (~200 KB by
                    // default) keeps up: a millisecond every BURST.
                    if (i + 1) % BURST == 0 {
                        std::thread::sleep(Duration::from_millis(1));
                    }
                }
            }
            Err(e) => self.reply(source, &format!("error: {status}, but no trajectory: {e}")),
        }
    }

    /// The written characters' joint trajectory, one JSON line a sample.
    fn trajectory(&self) -> Result<Vec<String>, AppError> {
        let strokes = self
            .studio
            .derived
            .characters()
            .and_then(crate::derived::CharacterWork::written_strokes)
            .ok_or(AppError::Unavailable("nothing written to send"))?;
        Ok(joint_lines(&strokes)?)
    }
}

/// The JSON lines of [`joint_samples`], one a sample.
pub fn joint_lines(strokes: &[lfd_core::trajectory::Stroke]) -> lfd_core::Result<Vec<String>> {
    Ok(joint_samples(strokes)?
        .iter()
        .map(|s| {
            serde_json::json!({
                "time": s.time,
                "name": JOINT_NAMES,
                "position": s.position,
                "pen_down": s.pen_down,
            })
            .to_string()
        })
        .collect())
}
