//! Which stretches of a long run the gait diagram shows at full resolution: the start, the
//! first and the worst fault, a fall, and the end. An overview of an hour squeezes some 3,600
//! cycles into 1,200 px; these windows show each step of the moments that matter.

/// The gait diagram's windows span this many step cycles ...
const WINDOW_CYCLES: f64 = 8.0;
/// ... but no less and no more than this (s); 10 s when the run has no step period.
const WINDOW_MIN_S: f64 = 6.0;
const WINDOW_MAX_S: f64 = 40.0;
const WINDOW_WITHOUT_PERIOD_S: f64 = 10.0;
/// A run up to this many windows long is readable in the overview alone: no windows.
const OVERVIEW_READABLE_WINDOWS: f64 = 3.0;
/// A fault's window starts this share of a window before the agent went down (its end shows
/// the healing); a fall's ends this share after it (its start shows what led to it).
const LEAD_IN: f64 = 0.25;

/// One window of the gait diagram (s), named by the moments it shows.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    pub name: String,
    pub from: f64,
    pub to: f64,
}

/// A fault as the windows see it: when the agent went down, and how long after it came back
/// the gait was steady again (`None`: not before the next fault or the end).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultMoment {
    pub down_at: f64,
    pub healed_after: Option<f64>,
}

/// How wide a window is for a gait of step period `median_period` (s).
pub fn window_width(median_period: Option<f64>) -> f64 {
    median_period.map_or(WINDOW_WITHOUT_PERIOD_S, |period| (WINDOW_CYCLES * period).clamp(WINDOW_MIN_S, WINDOW_MAX_S))
}

/// The windows of a run of `duration` s: none when the overview shows every step already;
/// otherwise the start, the first fault, the worst fault (the slowest to heal, one that never
/// healed first; the earlier of equals), the fall and the end, in time order. Windows that
/// overlap become one, named by all they show.
pub fn gait_windows(duration: f64, width: f64, faults: &[FaultMoment], fell_at: Option<f64>) -> Vec<Window> {
    if duration <= OVERVIEW_READABLE_WINDOWS * width {
        return Vec::new();
    }
    let around = |name: &str, start: f64| {
        let from = start.clamp(0.0, duration - width);
        Window { name: name.to_string(), from, to: from + width }
    };
    let mut windows = vec![around("start", 0.0)];
    if let Some(first) = faults.first() {
        windows.push(around("first fault", first.down_at - LEAD_IN * width));
    }
    // Never healed counts as slower than any healing.
    let slowness = |f: &FaultMoment| f.healed_after.unwrap_or(f64::INFINITY);
    let worst = faults.iter().reduce(|worst, f| if slowness(f) > slowness(worst) { f } else { worst });
    if let Some(worst) = worst {
        windows.push(around("worst fault", worst.down_at - LEAD_IN * width));
    }
    if let Some(t) = fell_at {
        windows.push(around("fall", t - (1.0 - LEAD_IN) * width));
    }
    windows.push(around("end", duration - width));
    merge_overlapping(windows)
}

/// Windows sorted by start, each overlapping run of them made one.
fn merge_overlapping(mut windows: Vec<Window>) -> Vec<Window> {
    windows.sort_by(|a, b| a.from.total_cmp(&b.from));
    let mut merged: Vec<Window> = Vec::new();
    for window in windows {
        match merged.last_mut() {
            Some(last) if window.from < last.to => {
                last.to = last.to.max(window.to);
                if !last.name.split(" and ").any(|name| name == window.name) {
                    last.name = format!("{} and {}", last.name, window.name);
                }
            }
            _ => merged.push(window),
        }
    }
    merged
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(windows: &[Window]) -> Vec<&str> {
        windows.iter().map(|w| w.name.as_str()).collect()
    }

    fn fault(down_at: f64, healed_after: Option<f64>) -> FaultMoment {
        FaultMoment { down_at, healed_after }
    }

    #[test]
    fn a_window_spans_eight_cycles_within_six_and_forty_seconds() {
        assert_eq!(window_width(Some(1.0)), 8.0);
        assert_eq!(window_width(Some(0.5)), 6.0);
        assert_eq!(window_width(Some(10.0)), 40.0);
        assert_eq!(window_width(None), 10.0);
    }

    #[test]
    fn a_short_run_needs_no_windows() {
        assert!(gait_windows(30.0, 10.0, &[fault(12.0, Some(1.0))], None).is_empty());
    }

    #[test]
    fn an_unfaulted_long_run_shows_its_start_and_its_end() {
        let windows = gait_windows(3600.0, 10.0, &[], None);
        assert_eq!(
            windows,
            [Window { name: "start".into(), from: 0.0, to: 10.0 }, Window { name: "end".into(), from: 3590.0, to: 3600.0 }]
        );
    }

    #[test]
    fn the_worst_fault_is_the_slowest_to_heal_and_one_that_never_healed_is_worse() {
        let faults = [fault(100.0, Some(0.5)), fault(1000.0, Some(2.0)), fault(2000.0, Some(1.0))];
        let windows = gait_windows(3600.0, 10.0, &faults, None);
        assert_eq!(names(&windows), ["start", "first fault", "worst fault", "end"]);
        assert_eq!((windows[1].from, windows[2].from), (97.5, 997.5), "a quarter of a window before the fault");
        let faults = [fault(100.0, Some(0.5)), fault(1000.0, Some(2.0)), fault(2000.0, None)];
        assert_eq!(gait_windows(3600.0, 10.0, &faults, None)[2].from, 1997.5);
    }

    #[test]
    fn a_fall_is_shown_with_what_led_to_it() {
        let windows = gait_windows(600.0, 10.0, &[], Some(300.0));
        assert_eq!(names(&windows), ["start", "fall", "end"]);
        assert_eq!((windows[1].from, windows[1].to), (292.5, 302.5));
    }

    #[test]
    fn overlapping_windows_become_one_named_by_all_it_shows() {
        // One fault is the first and the worst; the robot fell just after it.
        let windows = gait_windows(600.0, 10.0, &[fault(300.0, None)], Some(305.0));
        assert_eq!(names(&windows), ["start", "first fault and worst fault and fall", "end"]);
        assert_eq!((windows[1].from, windows[1].to), (297.5, 307.5));
    }

    #[test]
    fn windows_near_the_ends_stay_inside_the_run() {
        let windows = gait_windows(100.0, 10.0, &[fault(1.0, Some(1.0))], Some(99.0));
        assert_eq!(
            windows,
            [
                Window { name: "start and first fault and worst fault".into(), from: 0.0, to: 10.0 },
                Window { name: "fall and end".into(), from: 90.0, to: 100.0 }
            ]
        );
    }
}
