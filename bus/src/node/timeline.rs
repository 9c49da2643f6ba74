//! Timeline and scenario playback: the command line's timeline (scenario, `--fault`; absolute
//! ticks, those before the start tick skipped) and a scenario an operator started
//! (`HMI_PLAY_SCENARIO`; its offsets count from the tick it was started at).

use super::batch::Batch;
use crate::wire::{SOURCE_HMI, SOURCE_TIMELINE};
use sim_core::scenario::{SCENARIOS, TimedCommand};

/// A scenario an operator started.
#[derive(Debug, Clone, Copy)]
struct Playing {
    scenario: usize,
    base: u64,
    next: usize,
}

/// Both timelines and where each stands.
#[derive(Debug)]
pub struct Timeline<'a> {
    /// Sorted by tick.
    entries: &'a [TimedCommand],
    next: usize,
    /// Every scenario's timeline, for operators (built once, before the first tick).
    scenarios: Vec<Vec<TimedCommand>>,
    playing: Option<Playing>,
}

impl<'a> Timeline<'a> {
    /// `entries` sorted by tick; a run that starts at `start_tick` skips those before it.
    pub fn new(entries: &'a [TimedCommand], start_tick: u64, tick_ns: u64) -> Self {
        Self {
            entries,
            next: entries.iter().take_while(|c| c.tick < start_tick).count(),
            scenarios: SCENARIOS.iter().map(|s| s.timeline(tick_ns)).collect(),
            playing: None,
        }
    }

    /// The command line's commands due at tick `k`.
    pub fn latch(&mut self, k: u64, batch: &mut Batch) {
        while self.next < self.entries.len() && self.entries[self.next].tick <= k {
            let c = self.entries[self.next].command;
            self.next += 1;
            batch.push(c, SOURCE_TIMELINE, 0);
        }
    }

    /// An operator starts scenario `i` (an index into `SCENARIOS`) at tick `k`; one already
    /// playing is replaced.
    pub fn play_from(&mut self, i: usize, k: u64) {
        self.playing = Some(Playing { scenario: i, base: k, next: 0 });
    }

    /// The commands of the playing scenario due at tick `k` (those the tick cannot take wait).
    pub fn play(&mut self, k: u64, batch: &mut Batch) {
        let Some(mut p) = self.playing else { return };
        let timeline = &self.scenarios[p.scenario];
        while p.next < timeline.len() && p.base + timeline[p.next].tick <= k {
            if batch.push(timeline[p.next].command, SOURCE_HMI, 0).is_none() {
                break;
            }
            p.next += 1;
        }
        self.playing = if p.next >= timeline.len() { None } else { Some(p) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_core::command::Command;

    fn at(tick: u64, command: Command) -> TimedCommand {
        TimedCommand { tick, command }
    }

    #[test]
    fn the_command_line_timeline_latches_at_its_ticks_and_skips_before_the_start() {
        let entries =
            [at(2, Command::Stop), at(5, Command::Reset), at(5, Command::EStop), at(9, Command::Stop)];
        let mut t = Timeline::new(&entries, 3, 1_000_000);
        let mut b = Batch::default();
        t.latch(4, &mut b);
        assert!(b.commands().is_empty(), "tick 2 was before the start");
        t.latch(5, &mut b);
        assert_eq!(b.commands(), [Command::Reset, Command::EStop]);
        assert_eq!(b.source(0).0, SOURCE_TIMELINE);
        t.latch(100, &mut b);
        assert_eq!(b.commands().len(), 3);
    }

    #[test]
    fn a_played_scenario_counts_from_its_start_tick() {
        let tick_ns = 1_000_000;
        let i = (0..SCENARIOS.len()).find(|i| SCENARIOS[*i].timeline(tick_ns).len() > 1).expect("a scenario");
        let expected = SCENARIOS[i].timeline(tick_ns);
        let mut t = Timeline::new(&[], 0, tick_ns);
        t.play_from(i, 1000);
        let mut b = Batch::default();
        let last = expected.last().unwrap().tick;
        for k in 1000..=1000 + last {
            t.play(k, &mut b);
        }
        assert_eq!(b.commands(), expected.iter().map(|c| c.command).collect::<Vec<_>>());
        assert!(t.playing.is_none(), "done");
    }
}
