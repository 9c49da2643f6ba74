//! The inputs latched for one tick: the commands in apply order, each with its source (and a
//! controller frame's heartbeat) for its event. Allocated once, at most
//! `MAX_COMMANDS_PER_TICK` long.

use sim_core::command::Command;
use sim_core::outputs::MAX_COMMANDS_PER_TICK;

/// One tick's commands in apply order.
#[derive(Debug)]
pub struct Batch {
    commands: Vec<Command>,
    /// Per command: the `SOURCE_*` code and the controller's heartbeat (0 for others).
    sources: Vec<(u8, u64)>,
}

impl Default for Batch {
    fn default() -> Self {
        Self {
            commands: Vec::with_capacity(MAX_COMMANDS_PER_TICK),
            sources: Vec::with_capacity(MAX_COMMANDS_PER_TICK),
        }
    }
}

impl Batch {
    /// Empties it for the next tick (keeps the allocation).
    #[inline]
    pub fn clear(&mut self) {
        self.commands.clear();
        self.sources.clear();
    }

    /// Appends a command; its index in the batch, or `None` when the tick takes no more.
    #[inline]
    pub fn push(&mut self, c: Command, source: u8, heartbeat: u64) -> Option<usize> {
        if self.is_full() {
            return None;
        }
        self.commands.push(c);
        self.sources.push((source, heartbeat));
        Some(self.commands.len() - 1)
    }

    #[inline]
    pub fn is_full(&self) -> bool {
        self.commands.len() >= MAX_COMMANDS_PER_TICK
    }

    #[inline]
    pub fn commands(&self) -> &[Command] {
        &self.commands
    }

    /// The source code and heartbeat of command `i`.
    #[inline]
    pub fn source(&self, i: usize) -> (u8, u64) {
        self.sources[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tick_takes_at_most_max_commands_and_keeps_their_order() {
        let mut b = Batch::default();
        for i in 0..MAX_COMMANDS_PER_TICK {
            assert_eq!(b.push(Command::Reset, 1, i as u64), Some(i));
        }
        assert_eq!(b.push(Command::Reset, 1, 0), None);
        assert_eq!(b.source(3), (1, 3));
        b.clear();
        assert!(b.commands().is_empty());
        assert_eq!(b.push(Command::Reset, 2, 0), Some(0));
    }
}
