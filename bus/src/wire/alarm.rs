//! What a fault detector publishes on `scraper/<instance>/alarms`: per node tick, whether it
//! alarms, the fault it diagnoses and its score (docs/benchmark.md, live alarms).

use iceoryx2::prelude::ZeroCopySend;

/// One detector verdict on one node tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("scraper.Alarm.v1")]
pub struct Alarm {
    /// The node tick judged (the `tick` of the sample the detector read).
    pub tick: u64,
    /// The detector's own statistic (e.g. T², a residual in σ); NaN when it has none.
    pub score: f64,
    /// CLOCK_MONOTONIC at publication (ns), for the detector's latency.
    pub wall_time_ns: u64,
    /// 1 = alarm, 0 = none.
    pub alarm: u8,
    /// The diagnosed fault: `convert::fault_code` (1 = U1 …), 0 = none or not diagnosed.
    pub fault_code: u8,
    pub _pad: [u8; 6],
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    #[test]
    fn alarm_layout_has_no_implicit_padding() {
        assert_eq!(size_of::<Alarm>(), 32);
        assert_eq!(align_of::<Alarm>(), 8);
        let offsets = [
            (offset_of!(Alarm, tick), 0),
            (offset_of!(Alarm, score), 8),
            (offset_of!(Alarm, wall_time_ns), 16),
            (offset_of!(Alarm, alarm), 24),
            (offset_of!(Alarm, fault_code), 25),
            (offset_of!(Alarm, _pad), 26),
        ];
        for (got, want) in offsets {
            assert_eq!(got, want);
        }
    }
}
