//! `scraper-hmi monitor`: the terminal dashboard. A plain loop of poll the bus → draw → handle
//! keys over a [`state::Dashboard`]; [`render`] draws it, [`events`] maps keys to actions and
//! [`link`] keeps the connection (and survives the node dying and coming back).
//!
//! The terminal is in raw mode on the alternate screen while the dashboard runs, and restored on
//! every way out: return, error or panic (`ratatui::try_init` installs a panic hook that restores
//! it before the panic is reported).

mod events;
mod link;
mod render;
mod state;
mod targets;
#[cfg(test)]
mod tests;

use crate::cli::Cli;
use anyhow::{Context, Result};
use events::{Action, action_for, apply_to_menu};
use link::Link;
use ratatui::DefaultTerminal;
use ratatui::crossterm::event::{self, Event};
use state::Dashboard;
use std::time::{Duration, Instant};

/// How long one loop waits for a key before polling the bus and drawing again.
const KEY_POLL: Duration = Duration::from_millis(50);
/// The longest a command from the dashboard waits for the node's reply (the UI waits with it).
const REQUEST_TIMEOUT: Duration = Duration::from_millis(200);

/// Runs the dashboard until `q` (or Ctrl-C). Requests wait at most `timeout`, capped at
/// [`REQUEST_TIMEOUT`] so that a hung node cannot freeze the screen.
pub fn run(cli: &Cli, timeout: Duration) -> Result<()> {
    bus::services::validate_instance(&cli.instance)?;
    let request_timeout = timeout.min(REQUEST_TIMEOUT);
    let mut screen = Screen::enter()?;
    let mut state = Dashboard::new(&cli.instance);
    let mut link = Link::new(&cli.instance);
    loop {
        link.poll(&mut state, Instant::now());
        screen.0.draw(|frame| render::render(frame, &state)).context("drawing the dashboard")?;
        let mut waiting = KEY_POLL;
        while event::poll(waiting).context("reading the terminal")? {
            waiting = Duration::ZERO;
            let Event::Key(key) = event::read().context("reading the terminal")? else { continue };
            let Some(action) = action_for(key, &state.menu) else { continue };
            match apply_to_menu(&mut state.menu, action) {
                Some(Action::Quit) => return Ok(()),
                Some(Action::Send(op)) => {
                    let verdict = link.send(op, request_timeout, &mut state, Instant::now());
                    state.message = Some(verdict);
                }
                _ => {}
            }
        }
    }
}

/// The terminal in raw mode on the alternate screen; restored when dropped.
struct Screen(DefaultTerminal);

impl Screen {
    fn enter() -> Result<Self> {
        match ratatui::try_init() {
            Ok(terminal) => Ok(Self(terminal)),
            Err(e) => {
                ratatui::restore();
                Err(e).context("the dashboard needs a terminal (raw mode and alternate screen)")
            }
        }
    }
}

impl Drop for Screen {
    fn drop(&mut self) {
        ratatui::restore();
    }
}
