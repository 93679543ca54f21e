//! Leg identities and the coordination topology of the paper, as data.
//!
//! Legs are numbered front to rear on each side: `L1 L2 L3` on the left (+y),
//! `R1 R2 R3` on the right (-y). The body frame is x forward, y left, z up.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// Which way the body travels along its own x axis. The rules' rear-to-front hierarchy
/// (promotions, lift-off priority) runs along it: walking backwards, the front legs are the
/// "rear" ones. Sideways walking has no rear along the travel; it keeps the body's own
/// rear-to-front order (our reading: the rules need *a* fixed wave order, not a particular
/// one). Turning tighter than the body is wide (in place) the two sides travel opposite
/// ways, and each side's rear is along its own travel ([`Travel::Spin`]; the rules use it
/// for a tripod's halves, see `leg_agent::rules::wave::travel`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Travel {
    Forward,
    Backward,
    /// The feet on the `backward` side swing backwards along the body, the other side's
    /// forwards. Why each side its own order: with one order for both, one side's wave runs
    /// against its travel and the other's with it, the two sides settle to periods 0.7 %
    /// apart (turning in place at 0.2 rad/s: 2.239 s on the side walking backwards, 2.254 s
    /// on the other, the same mirrored turning the other way) and drift against each other.
    /// With each side's own order the rules are the same under the half turn about the
    /// body's centre that maps one side onto the other (L1 <-> R3), as the robot is; the
    /// hindmost legs are then diagonal (L1 and R3 turning counter-clockwise), and each
    /// side's foremost leg promotes the other side's hindmost, its contralateral neighbour
    /// (see [`LegId::promotion_targets`]).
    Spin {
        backward: Side,
    },
}

impl Travel {
    /// The travel of a body commanded to move forwards at `forward_velocity` (m/s) and turn
    /// at `yaw_rate` (rad/s, counter-clockwise), its feet `side_width` (m) either side of its
    /// centre line: a side travels backwards where its feet swing backwards, where
    /// `forward_velocity - yaw_rate * y` at the side's feet is negative. Without turning, or
    /// turning wider than `side_width`, both sides travel as the body does.
    pub fn of_walk(forward_velocity: f64, yaw_rate: f64, side_width: f64) -> Travel {
        let backward = |side: Side| forward_velocity - yaw_rate * side.sign() * side_width < 0.0;
        match (backward(Side::Left), backward(Side::Right)) {
            (false, false) => Travel::Forward,
            (true, true) => Travel::Backward,
            (true, false) => Travel::Spin { backward: Side::Left },
            (false, true) => Travel::Spin { backward: Side::Right },
        }
    }

    /// Whether the legs on `side` travel backwards.
    pub fn backward_on(self, side: Side) -> bool {
        match self {
            Travel::Forward => false,
            Travel::Backward => true,
            Travel::Spin { backward } => side == backward,
        }
    }
}

/// Which side of the body a leg is mounted on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// +1 for the left side (+y), -1 for the right side.
    pub fn sign(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }

    pub fn opposite(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
}

/// Body segment of a leg: 1 front, 2 middle, 3 rear.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Segment {
    Front = 1,
    Middle = 2,
    Rear = 3,
}

/// One of the six legs. The discriminant is the leg's index in every per-leg array.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[repr(u8)]
pub enum LegId {
    L1 = 0,
    L2 = 1,
    L3 = 2,
    R1 = 3,
    R2 = 4,
    R3 = 5,
}

impl LegId {
    pub const ALL: [LegId; 6] = [LegId::L1, LegId::L2, LegId::L3, LegId::R1, LegId::R2, LegId::R3];

    pub const COUNT: usize = 6;

    pub fn index(self) -> usize {
        self as usize
    }

    pub fn from_index(index: usize) -> Option<LegId> {
        LegId::ALL.get(index).copied()
    }

    pub fn side(self) -> Side {
        match self {
            LegId::L1 | LegId::L2 | LegId::L3 => Side::Left,
            LegId::R1 | LegId::R2 | LegId::R3 => Side::Right,
        }
    }

    pub fn segment(self) -> Segment {
        match self {
            LegId::L1 | LegId::R1 => Segment::Front,
            LegId::L2 | LegId::R2 => Segment::Middle,
            LegId::L3 | LegId::R3 => Segment::Rear,
        }
    }

    /// The leg on `side` in `segment`.
    pub fn at(side: Side, segment: Segment) -> LegId {
        match (side, segment) {
            (Side::Left, Segment::Front) => LegId::L1,
            (Side::Left, Segment::Middle) => LegId::L2,
            (Side::Left, Segment::Rear) => LegId::L3,
            (Side::Right, Segment::Front) => LegId::R1,
            (Side::Right, Segment::Middle) => LegId::R2,
            (Side::Right, Segment::Rear) => LegId::R3,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            LegId::L1 => "L1",
            LegId::L2 => "L2",
            LegId::L3 => "L3",
            LegId::R1 => "R1",
            LegId::R2 => "R2",
            LegId::R3 => "R3",
        }
    }

    /// The ipsilateral leg in front of this one, if any.
    pub fn ipsilateral_front(self) -> Option<LegId> {
        match self.segment() {
            Segment::Front => None,
            Segment::Middle => Some(LegId::at(self.side(), Segment::Front)),
            Segment::Rear => Some(LegId::at(self.side(), Segment::Middle)),
        }
    }

    /// The ipsilateral leg behind this one, if any.
    pub fn ipsilateral_rear(self) -> Option<LegId> {
        match self.segment() {
            Segment::Front => Some(LegId::at(self.side(), Segment::Middle)),
            Segment::Middle => Some(LegId::at(self.side(), Segment::Rear)),
            Segment::Rear => None,
        }
    }

    /// The leg of the same segment on the other side.
    pub fn contralateral(self) -> LegId {
        LegId::at(self.side().opposite(), self.segment())
    }

    /// Adjacent legs in the paper's sense (rule 1): the ipsilateral front and rear legs and
    /// the contralateral leg of the same segment. A middle leg has three, the others two.
    pub fn neighbours(self) -> Vec<LegId> {
        [self.ipsilateral_front(), self.ipsilateral_rear(), Some(self.contralateral())].into_iter().flatten().collect()
    }

    /// The ipsilateral leg ahead of this one in its side's direction of travel, if any.
    pub fn ahead(self, travel: Travel) -> Option<LegId> {
        if travel.backward_on(self.side()) { self.ipsilateral_rear() } else { self.ipsilateral_front() }
    }

    /// The ipsilateral leg behind this one in its side's direction of travel, if any.
    pub fn behind(self, travel: Travel) -> Option<LegId> {
        if travel.backward_on(self.side()) { self.ipsilateral_front() } else { self.ipsilateral_rear() }
    }

    /// How far back this leg stands along its side's direction of travel: 3 for the hindmost
    /// (L3/R3 walking forwards, L1/R1 walking backwards, L1/R3 spinning counter-clockwise),
    /// 1 for the foremost.
    pub fn hindmost_rank(self, travel: Travel) -> u8 {
        match (travel.backward_on(self.side()), self.segment()) {
            (false, Segment::Rear) | (true, Segment::Front) => 3,
            (_, Segment::Middle) => 2,
            _ => 1,
        }
    }

    /// The legs this leg promotes (rules 2 and 3) when the body travels `travel`, in
    /// priority order.
    ///
    /// The paper's hierarchy: rear legs promote middle legs, middle legs promote front legs,
    /// and the ipsilateral leg has priority over the contralateral one ("L3 promotes L2
    /// before promoting R2"). Front legs promote nobody: the wave of coordination runs from
    /// rear to front. "Rear" is along the direction of travel: walking backwards the front
    /// legs promote the middle ones (see [`Travel`]). The contralateral target is the leg
    /// *diagonally ahead*, which is not an adjacent leg in the rule-1 sense; the promoted leg
    /// therefore also listens to its promoters (see [`LegId::promoters`]). Spinning, the
    /// other side's hierarchy runs the other way, so the leg diagonally ahead is not ahead
    /// along its own side: a leg promotes only its ipsilateral leg ahead, and the foremost
    /// leg, which would promote nobody, promotes its contralateral neighbour, the other
    /// side's hindmost. That closes the promotions into one ring through both sides
    /// (L1 L2 L3 R3 R2 R1 turning counter-clockwise): without it the two hindmost legs go
    /// by distance alone, one of them steps on its own period (0.6 % shorter) and drifts
    /// through its half (measured, 0.2 rad/s: from random starts 2.0-8.0 cycles, median
    /// 5.4, against 1.1-2.3, median 1.3 with the ring).
    pub fn promotion_targets(self, travel: Travel) -> Vec<LegId> {
        match (self.ahead(travel), travel) {
            (None, Travel::Spin { .. }) => vec![self.contralateral()],
            (None, _) => Vec::new(),
            (Some(ahead), Travel::Spin { .. }) => vec![ahead],
            (Some(ahead), _) => vec![ahead, ahead.contralateral()],
        }
    }

    /// The legs whose swing onset or touch-down may promote this leg, each with the priority
    /// this leg has among that promoter's targets (0 = first choice).
    pub fn promoters(self, travel: Travel) -> Vec<(LegId, usize)> {
        LegId::ALL
            .into_iter()
            .filter_map(|source| {
                source.promotion_targets(travel).iter().position(|&target| target == self).map(|priority| (source, priority))
            })
            .collect()
    }

    /// The legs around the body in the order their feet stand on the support polygon's edge
    /// (L1 L2 L3 R3 R2 R1, and back to L1).
    pub const RING: [LegId; 6] = [LegId::L1, LegId::L2, LegId::L3, LegId::R3, LegId::R2, LegId::R1];

    /// The nearest legs before and after me on [`LegId::RING`] that are not `lost` (bit mask
    /// of [`crate::AgentId::bit`]): with nothing lost, my support polygon's neighbours; with
    /// L2 lost, L1 and L3 border each other.
    pub fn ring_neighbours(self, lost: u8) -> [LegId; 2] {
        let at = LegId::RING.iter().position(|&leg| leg == self).expect("every leg is on the ring");
        let there = |leg: &LegId| lost & crate::AgentId::Leg(*leg).bit() == 0;
        let step = |direction: usize| {
            (1..6).map(|k| LegId::RING[(at + direction * k) % 6]).find(there).unwrap_or(LegId::RING[(at + direction) % 6])
        };
        [step(5), step(1)]
    }

    /// The legs whose state a leg beside a gap needs too (rule 19): those two places away on
    /// [`LegId::RING`], which border it when the leg between them is lost.
    pub fn across_a_gap(self) -> [LegId; 2] {
        let at = LegId::RING.iter().position(|&leg| leg == self).expect("every leg is on the ring");
        [LegId::RING[(at + 4) % 6], LegId::RING[(at + 2) % 6]]
    }

    /// The legs a leg's process subscribes to: [`LegId::observed_legs`] and
    /// [`LegId::across_a_gap`].
    pub fn subscribed_legs(self) -> Vec<LegId> {
        let mut legs = self.observed_legs();
        legs.extend(self.across_a_gap());
        legs.sort();
        legs.dedup();
        legs
    }

    /// Every leg whose state this leg's controller needs, in either direction of travel: its
    /// neighbours and its promoters, and the higher-priority targets of those promoters (to
    /// know whether a promotion was meant for this leg). Sorted, without duplicates, never
    /// containing the leg itself.
    pub fn observed_legs(self) -> Vec<LegId> {
        let mut legs = self.neighbours();
        for travel in [Travel::Forward, Travel::Backward] {
            for (promoter, priority) in self.promoters(travel) {
                legs.push(promoter);
                legs.extend(promoter.promotion_targets(travel).into_iter().take(priority));
            }
        }
        legs.retain(|&leg| leg != self);
        legs.sort();
        legs.dedup();
        legs
    }
}

/// Why the robot cannot walk statically stable without the `lost` legs, or `None` if it may.
/// A side left with one leg cannot lift it: the other side's three feet stand on one line,
/// a support polygon without an inside, so the centre of mass would fall over that edge; a
/// side with none cannot even stand. (Which of the sets this allows a gait really exists for
/// is measured, not claimed: docs/results.md.)
pub fn no_stable_walk_without(lost: &[LegId]) -> Option<String> {
    [Side::Left, Side::Right].into_iter().find_map(|side| {
        let left = LegId::ALL.iter().filter(|leg| leg.side() == side && !lost.contains(leg)).count();
        let name = if side == Side::Left { "left" } else { "right" };
        match left {
            0 => Some(format!("no {name} leg is left: the robot cannot stand")),
            1 => Some(format!(
                "one {name} leg is left: it can never lift, as the other side's feet alone stand on one line (a support polygon without an inside)"
            )),
            _ => None,
        }
    })
}

impl fmt::Display for LegId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Error for a string that is not one of the six leg ids.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown leg id {0:?}: allowed are L1, L2, L3, R1, R2, R3")]
pub struct UnknownLegId(pub String);

impl FromStr for LegId {
    type Err = UnknownLegId;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        LegId::ALL.into_iter().find(|leg| leg.as_str().eq_ignore_ascii_case(s.trim())).ok_or_else(|| UnknownLegId(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_ring_skips_a_lost_leg_and_its_neighbours_border_each_other() {
        let bit = |leg: LegId| crate::AgentId::Leg(leg).bit();
        assert_eq!(LegId::L1.ring_neighbours(0), [LegId::R1, LegId::L2]);
        assert_eq!(LegId::L2.ring_neighbours(0), [LegId::L1, LegId::L3]);
        assert_eq!(LegId::L1.ring_neighbours(bit(LegId::L2)), [LegId::R1, LegId::L3]);
        assert_eq!(LegId::L3.ring_neighbours(bit(LegId::L2) | bit(LegId::R3)), [LegId::L1, LegId::R2]);
        assert_eq!(LegId::L1.across_a_gap(), [LegId::R2, LegId::L3]);
        for leg in LegId::ALL {
            let subscribed = leg.subscribed_legs();
            assert!(leg.observed_legs().iter().chain(&leg.across_a_gap()).all(|l| subscribed.contains(l)), "{leg}");
            assert!(!subscribed.contains(&leg));
        }
    }

    use super::*;
    use LegId::*;

    #[test]
    fn indices_round_trip() {
        for (i, leg) in LegId::ALL.into_iter().enumerate() {
            assert_eq!(leg.index(), i);
            assert_eq!(LegId::from_index(i), Some(leg));
            assert_eq!(leg.as_str().parse::<LegId>(), Ok(leg));
        }
        assert!("L4".parse::<LegId>().is_err());
        assert_eq!(LegId::from_index(6), None);
    }

    #[test]
    fn neighbours_follow_the_paper() {
        assert_eq!(L1.neighbours(), vec![L2, R1]);
        assert_eq!(L2.neighbours(), vec![L1, L3, R2]);
        assert_eq!(L3.neighbours(), vec![L2, R3]);
        assert_eq!(R1.neighbours(), vec![R2, L1]);
        assert_eq!(R2.neighbours(), vec![R1, R3, L2]);
        assert_eq!(R3.neighbours(), vec![R2, L3]);
    }

    #[test]
    fn adjacency_is_symmetric() {
        for a in LegId::ALL {
            for b in a.neighbours() {
                assert!(b.neighbours().contains(&a), "{a} -> {b} not symmetric");
            }
        }
    }

    #[test]
    fn promotion_runs_rear_to_front_ipsilateral_first() {
        assert_eq!(L3.promotion_targets(Travel::Forward), vec![L2, R2]);
        assert_eq!(R3.promotion_targets(Travel::Forward), vec![R2, L2]);
        assert_eq!(L2.promotion_targets(Travel::Forward), vec![L1, R1]);
        assert_eq!(R2.promotion_targets(Travel::Forward), vec![R1, L1]);
        assert!(L1.promotion_targets(Travel::Forward).is_empty());
        assert!(R1.promotion_targets(Travel::Forward).is_empty());
        for leg in LegId::ALL {
            for target in leg.promotion_targets(Travel::Forward) {
                assert!(target.segment() < leg.segment(), "{leg} promotes {target}");
            }
        }
    }

    #[test]
    fn promoters_invert_the_targets() {
        assert_eq!(L2.promoters(Travel::Forward), vec![(L3, 0), (R3, 1)]);
        assert_eq!(R1.promoters(Travel::Forward), vec![(L2, 1), (R2, 0)]);
        assert!(L3.promoters(Travel::Forward).is_empty());
    }

    #[test]
    fn walking_backwards_the_front_legs_are_the_rear_ones() {
        assert_eq!(L1.promotion_targets(Travel::Backward), vec![L2, R2]);
        assert_eq!(R2.promotion_targets(Travel::Backward), vec![R3, L3]);
        assert!(L3.promotion_targets(Travel::Backward).is_empty());
        assert_eq!(L2.promoters(Travel::Backward), vec![(L1, 0), (R1, 1)]);
        assert_eq!(R1.hindmost_rank(Travel::Backward), 3);
        assert_eq!(R3.hindmost_rank(Travel::Forward), 3);
        assert_eq!(L2.hindmost_rank(Travel::Backward), 2);
    }

    #[test]
    fn only_a_turn_tighter_than_the_body_is_wide_spins_and_each_side_then_has_its_own_rear() {
        assert_eq!(Travel::of_walk(0.1, 0.0, 0.3), Travel::Forward);
        assert_eq!(Travel::of_walk(-0.1, 0.0, 0.3), Travel::Backward);
        assert_eq!(Travel::of_walk(0.0, 0.0, 0.3), Travel::Forward);
        // A circle of radius 0.5 m: both sides travel forwards.
        assert_eq!(Travel::of_walk(0.05, 0.1, 0.3), Travel::Forward);
        // Turning in place counter-clockwise the left feet swing backwards.
        let spin = Travel::of_walk(0.0, 0.2, 0.3);
        assert_eq!(spin, Travel::Spin { backward: Side::Left });
        assert_eq!(Travel::of_walk(0.0, -0.2, 0.3), Travel::Spin { backward: Side::Right });
        assert_eq!((L1.hindmost_rank(spin), R3.hindmost_rank(spin)), (3, 3));
        assert_eq!((L3.hindmost_rank(spin), R1.hindmost_rank(spin)), (1, 1));
        // One ring of promotions through both sides: L1 L2 L3 R3 R2 R1 (L1).
        assert_eq!(L1.promotion_targets(spin), vec![L2]);
        assert_eq!(L3.promotion_targets(spin), vec![R3]);
        assert_eq!(R2.promotion_targets(spin), vec![R1]);
        assert_eq!(R1.promotion_targets(spin), vec![L1]);
        assert_eq!(L2.promoters(spin), vec![(L1, 0)]);
        assert_eq!(R3.promoters(spin), vec![(L3, 0)]);
    }

    #[test]
    fn a_leg_observes_what_it_needs_in_either_direction() {
        // R2, promoted second by L3 (forwards) and by L1 (backwards), must see its promoters
        // and their first choice L2.
        assert_eq!(R2.observed_legs(), vec![L1, L2, L3, R1, R3]);
        assert_eq!(L3.observed_legs(), vec![L2, R2, R3]);
        for leg in LegId::ALL {
            let spins = [Travel::Spin { backward: Side::Left }, Travel::Spin { backward: Side::Right }];
            for travel in [Travel::Forward, Travel::Backward].into_iter().chain(spins) {
                for (promoter, _) in leg.promoters(travel) {
                    assert!(leg.observed_legs().contains(&promoter), "{leg} does not observe its promoter {promoter}");
                }
            }
        }
    }
}
