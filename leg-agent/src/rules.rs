//! The local coordination rules, as pure functions of what one leg observes: the states its
//! observed legs published on the previous tick, and the phases they had the tick before.
//!
//! Our readings of the paper (it is loose in places):
//!
//! - **Rule 1, swing inhibition.** While an adjacent leg swings, my PEP moves rearwards to
//!   my rear limit (nominal PEP minus `inhibition_shift`, or less along a stride axis where
//!   the workspace ends sooner, e.g. walking sideways): I lift off only if I get that far,
//!   where the workspace forces a step anyway. Because a leg sees its neighbours one tick
//!   late, two adjacent legs could otherwise decide to lift off on the same tick; a
//!   *handshake* prevents that: a leg past its PEP first publishes `swing_request`, and lifts
//!   off on the next tick only if no adjacent leg with priority also requested. Priority: the
//!   leg further through its stance (`progress`), then rear before front, then left before
//!   right. Both legs decide from the same two published states, so they always agree.
//! - **Rule 2, promotion at lift-off.** When a promoter starts to swing (its phase turns from
//!   stance to a swing phase), it promotes the first of its targets (rear -> middle -> front,
//!   ipsilateral before contralateral, see `LegId::promotion_targets`) that is in stance: that
//!   leg's PEP moves forwards by `lift_off_promotion`.
//! - **Rule 3, promotion at touch-down.** The paper says a leg touching down at its AEP
//!   promotes a neighbour "by shifting that neighbour's AEP forward, encouraging it to lift
//!   off sooner". Moving the AEP of a leg in stance does not change when it lifts off, so we
//!   read "AEP" as the extreme position that ends the neighbour's stance: its PEP moves
//!   forwards by `touch_down_promotion`. This is Cruse's rule 2 ("start of stance excites
//!   start of swing of the anterior leg"), with the paper's hierarchy for which leg is promoted.
//! - **Rule 1 also guards static stability** ("this rule prioritizes static stability"):
//!   when a leg lifts off, the support polygon loses the triangle between the leg's foot and
//!   the feet of its two hull neighbours, which are its adjacent legs (a front leg's are the
//!   contralateral front leg and the ipsilateral middle leg, a middle leg's the ipsilateral
//!   front and rear legs). From its neighbours' published foot positions a leg can therefore
//!   tell, locally, how far the centre of mass (the body origin) would be from the new
//!   support edge; below `min_stability_margin` it does not lift off yet (it waits for a
//!   neighbour to step), like an inhibited leg. Our reading where the paper is silent: the
//!   rest of the support lies on the side of that edge where the legs across the body stand,
//!   so a foot standing inside its neighbours' edge (a middle leg turning) loses nothing.
//! - Forward shifts add up to at most `max_forward_shift` and are cleared when the leg lifts
//!   off: each stance starts from the nominal PEP.
//! - **"Rear" is along the direction of travel** (`schemas::Travel`, from the body command
//!   every leg receives): walking backwards the front legs promote the middle ones, the
//!   middle legs the rear ones, and the hindmost pair along the travel wins lift-off ties.
//!   Sideways walking has no rear along the travel; it keeps the body's rear-to-front
//!   order: rules 2 and 3 need *a* fixed wave order to coordinate, not a particular one.
//!   Turning tighter than the body is wide (in place) the two sides travel opposite ways,
//!   and one order for both ran with one side's travel and against the other's: the sides
//!   settled to periods 0.7 % apart and drifted against each other (0.2 rad/s: steady only
//!   after 3.4 cycles from the nominal pose). There each side's rear is along its own travel
//!   (`schemas::Travel::Spin`, [`travel`]) and the promotions run in one ring through both
//!   sides, where the gait is two halves; a wave (slower turning) keeps the body's order.
//!   Measured (in physics, nominal or random start): backwards at 0.1 m/s settles
//!   tripod-like like forwards (seed 0: t_c 1.2 s); turning in place: README ("Walking in
//!   other directions").
//! - **Rule 5, a searching leg is no support** (ours, for uneven ground). A leg that found no
//!   ground at its AEP keeps lowering its foot (`Search`); until it feels contact it carries
//!   nothing, so for rule 1 it counts like a swinging neighbour: the legs next to it do not
//!   lift off (unless urgent). Switched off, a searching neighbour counts as support, as if
//!   the ground were where it was expected. Measured on vs off: see the README ("Walking on
//!   uneven ground").
//! - **Rule 6, a stance foot seeks load** (ours, for compliance and uneven ground). A leg in
//!   stance whose foot does not feel the ground presses it down at `gait.stance_height_rate`
//!   until it does. Touch-down is sensed one tick late while the foot still descends, so a
//!   foot comes to rest a few millimetres above where it met the ground; the body agent's
//!   posture correction moves all stance feet rigidly (`body_agent::posture`) and would leave
//!   such a foot unloaded for the whole stance. Measured off: on flat ground `hexapod run
//!   --in-process` (seed 0, nominal start) stalled after 4.4 s with three unloaded feet and
//!   the governor at a standstill (0.37 m in 20 s instead of 1.93 m) before rules 8-10; with
//!   them it walks 1.93 m, less evenly (speed CV 0.072 against 0.040). On rough ground it
//!   matters (README, "Walking on uneven ground").
//! - **Rule 7, the elevator reflex** (ours, after the stick insect's; for steps). A swinging
//!   foot that meets something that pushes it back against its swing more than it holds it
//!   up (the ground reaction's horizontal part against the swing direction exceeds its
//!   vertical part: a riser, not a floor) is not touching down: it rises by
//!   `rules.elevator_height` more, once per swing, and carries on to its AEP, where it
//!   searches down for the ground from that height. Without it a foot that meets a riser in
//!   the descending half of its swing takes it for ground and stands against it, and a step
//!   higher than the swing's lift (5 cm) cannot be climbed at all. Measured on vs off: see
//!   the README ("Walking on uneven ground").
//! - **The first step from an unknown pose: rules 8, 9 and 10** (ours, for the paper's random
//!   start; measured on vs off in the README, "The first step"). The legs fall into two
//!   *halves*, the tripods L1-L3-R2 and L2-R1-R3: every adjacent pair has one leg in each
//!   (rule 1's neighbour graph is bipartite), so a leg two steps away is in my half and my
//!   neighbours are in the other. A leg held back by rule 1 because a neighbour swings
//!   publishes it (`LegState::held_by_swing`); from that, a leg sees which half swings
//!   without seeing the swinging leg itself. The rules apply while a leg makes its *first
//!   step*: until its first touch-down after a swing, when its foot stands wherever the start
//!   (or its previous incarnation) left it and its stance has no history. Without them the
//!   first steps come at random moments: two legs of one half lift off one after the other
//!   and their common neighbours wait through both swings, or legs of both halves lift off
//!   together; the lags this leaves are handed from leg to leg, one hop per half cycle
//!   (the rules only ever delay a leg), and the gait locks only after the second or third
//!   step. With them the halves form in the first step.
//!   - **Rule 8, join my half** (`first-step-join`): when a neighbour is held back by a swing,
//!     the swinging leg is two steps away, in my half: I lift off too, at once, from wherever
//!     my foot is (not waiting for my PEP; rule 1, its handshake and the stability guard
//!     still apply). Only when I saw that swing begin, within [`JOIN_WINDOW`] of a swing's
//!     duration: a leg that joins a swing late (a new incarnation finding its half already
//!     in the air) swings on into the other half's turn and its neighbours wait through both
//!     swings; it waits for its half's next swing instead.
//!   - **Rule 9, not into the other half's swing** (`first-step-wait`): while a leg two steps
//!     away is held back by a swing, the swinging leg is in the other half (not me, and not a
//!     neighbour of mine, or rule 1 would hold me too): I do not lift off, even past my PEP
//!     (unless urgent), so that I swing with my half. For a front or rear leg this is the
//!     diagonally opposite leg (L1-R3, R1-L3), the only leg of the other half it is not
//!     adjacent to; a middle leg is adjacent to the whole other half, so rule 1 covers it.
//!     (The legs two steps away that a leg observes, R2 for L1 and L3, L2 for R1 and R3,
//!     suffice: every leg of the other half borders one of them.)
//!   - **Rule 10, the front leg yields** (`first-step-yield`): two diagonally opposite legs
//!     can decide to lift off on the same tick, before either can see the other (rule 9 sees
//!     a swing two ticks late). A leg whose first swing is still in its lift-off buffer and
//!     that sees the other half begin to swing puts its foot back down (it searches for the
//!     ground it just left; that was no step) if it is the front leg of the two along the
//!     travel; the rear one swings on (the handshake's order: rear legs first).
//!
//!   In the steady gait no leg makes a first step, so the rules leave it as it was; they also
//!   serve a restarted leg's new incarnation rejoining a walk.
//! - **Rule 11, re-coordinate after a disturbance** (`recoordination`, ours): a disturbance
//!   makes the next step of the legs it disturbed a first step again, so that rules 8-10 form
//!   the halves anew in one step instead of the rules handing the lags on from leg to leg.
//!   A leg sees a disturbance locally: an observed leg *comes back* (a new incarnation, or a
//!   state again after none: while it was down its neighbours waited for it, so they are out
//!   of step with each other and with it); or the body command changes the walk's direction
//!   (a reversal of the travel, or the stride axis at my foot turned by more than
//!   [`RECOORDINATION_TURN_DEG`]): every leg receives the command, so all of them start anew
//!   together; or the walk's speed changes the steady gait (its swing slots, rule 13, by at
//!   least [`RECOORDINATION_SLOT_CHANGE`]: 0.1 -> 0.05 m/s turns two tripods into a
//!   tetrapod's wave). The walk's speed, not the body's: the body agent's stability governor
//!   scales the commanded speed all the time, and the command says by how much
//!   (`BodyCommand::governor_scale`), so the legs tell its changes from the profile's. The
//!   news spreads: each leg publishes the number of the latest disturbance it
//!   knows of (`LegState::disturbance`; a leg that sees one raises it past every number it
//!   heard of, every leg takes over the highest its observed legs publish), and a higher
//!   number than before makes the next step a first step too. A leg far from a restarted one
//!   would otherwise step on in the old rhythm while its half waits for the newcomer
//!   (measured: R3 killed, L1 lifted off 0.3 s before its half-mates R2 and L3, and the
//!   gait was steady again only after 2 cycles). A number, not a flag: it spreads in a few
//!   ticks and never comes back, where a flag's rising edges would echo between legs
//!   entering and leaving their first steps. The first step then ends as any first step
//!   does, at the leg's next touch-down after a swing, unless that swing was *out of turn*:
//!   a first step that lifted off while legs swung, not with its half's swing that just
//!   began (its foot reached its rear limit while it waited: a newcomer whose predecessor
//!   died mid-swing lands far back), and that does not land with its half (rule 17). Its
//!   touch-down is then a disturbance of its own, announced like the others, so that it
//!   joins its half's next swing (rule 8) and its half waits for it (rule 9) instead of
//!   stepping a fraction of a cycle apart for several cycles (measured: R3 killed
//!   mid-swing, steady again after 6.5 s without this, 1 cycle with it).
//! - **Rule 12, a half waits for its legs** (`wait-for-my-half`, ours): a leg past its PEP
//!   that rule 1 holds back because a neighbour gives no support without swinging (it is
//!   missing, restarting, or searching for the ground) publishes it
//!   (`LegState::waiting_for_support`); a leg that sees a leg two steps away, in its half,
//!   waiting so does not lift off either (unless urgent). Without it a fault splits a half:
//!   measured, R3 killed mid-swing, its neighbours R2 and L3 waited 0.34 s for its new
//!   incarnation to land while their half-mate L1 stepped on time, and the gait was steady
//!   again only 2.4 s (1.2 cycles) after the new incarnation's first command; the half
//!   that steps together after the wait is steady at once. And the leg they waited for lets
//!   them go first: a first step does not lift off (unless urgent) while a neighbour waits
//!   for support. Otherwise a new incarnation that lands past its PEP requests on its first
//!   tick in stance, one tick before its waiting neighbours can see it stand, wins the
//!   handshake, and they wait through its swing too (measured: L3 killed mid-swing, the
//!   other half stepped a whole swing late). In the steady gait no leg waits for a missing
//!   or searching neighbour, so the rule changes nothing there.
//! - **Rule 13, the first step as a wave** (`first-step-wave`, ours): rules 8-10 form the
//!   tripod's two halves, which is the steady gait only where a cycle has two swing slots.
//!   A cycle lasts t_swing + stride / v and its swings follow each other one t_swing apart
//!   (rule 3: a leg lifts off as the leg behind it touches down), so it has
//!   stride / (v t_swing) + 1 slots ([`swing_slots`]): 2 at the paper's 0.1 m/s, 3 at
//!   0.05 m/s, 6 at 0.02 m/s. With more, the steady gait is a wave. Measured (ideal ground
//!   and physics, every start): on each side the lift-offs run from rear to front one slot
//!   apart, and one side is a slot behind the other: L3, then L2 and R3, then L1 and R2,
//!   then R1 (or the mirror image, R3 first), slots taken modulo the cycle (at 0.05 m/s R1
//!   swings with L3; at 0.02 m/s two slots stay empty). Rules 8-10 started that wave as two
//!   halves and the legs needed two to three cycles to drift into it (ideal ground, 50
//!   starts, median: 2.4 cycles at 0.02 m/s, 1.7 at 0.05 m/s). Rule 13 forms the wave in the
//!   first step instead, at a speed with at least [`WAVE_SLOTS`] slots (rules 8-10 are then
//!   off): the hindmost pair along the travel starts at once (the handshake lets one go
//!   first); every other first step waits, even past its PEP (unless urgent), until its
//!   *wave predecessor* touches down ([`wave_predecessor`]: the ipsilateral leg behind it;
//!   for a hindmost leg, the other hindmost leg), then lifts off from wherever its foot is
//!   (rule 1, its handshake and the stability guard still apply). That is the steady
//!   pattern from the first lift-off on. Up to [`FOLDED_WAVE_SLOTS`] slots the wave's last
//!   first step (slot 3) would come a whole cycle after its first: that leg, the foremost on
//!   the side that started second, joins its diagonal's first swing instead (slot 3 is slot
//!   0 there): a foremost leg's first step lifts off when it sees a leg two steps away begin
//!   to be held back by a swing, within rule 8's [`JOIN_WINDOW`] (not held itself, that
//!   swing is the diagonal hindmost leg's). Rule 11 counts a first step as out of turn when it
//!   lifted off before its turn. The legs take the speed of the *walk*, not the body's: the
//!   body command says how much the stability governor slows the body
//!   (`BodyCommand::governor_scale`), which at 0.1 m/s dips to 0.065 m/s in the first step,
//!   a wave's speed by the slots.
//! - **Rule 14, a newcomer finishes its predecessor's swing** (`finish-swing`, ours): a leg
//!   killed in its swing leaves its foot in the air (the motors hold their last targets).
//!   Its new incarnation used to lower the foot where it found it; a leg killed early in its
//!   swing holds its foot near the back of its stride, and standing there it stepped again
//!   at once, out of turn, while its neighbours, the other half, waited through that extra
//!   swing (measured: L3 killed 0.25 s into its swing, down and up again 0.14 s after its
//!   restart, the other half's swing 0.66 s late, steady again after 2.07 cycles). Now a
//!   newcomer whose foot is in the air more than half a stride short of its AEP swings on
//!   to the AEP from where the foot is held, in the share of a swing the distance needs (at
//!   most one), rising no higher than a swing does; nearer the AEP it lowers the foot where
//!   it is, as before (a finishing swing there was a new lift for nothing: measured, a kill
//!   late in a swing healed 0.17 cycles slower). Only a newcomer in the air at its first
//!   tick: the starts and the steady gait are as they were. Tried instead and not kept: the
//!   newcomer standing through the other half's swing and lifting off with its half's next
//!   one (100 kills: p95 1.46 -> 1.83 cycles, walked 1 % less). Measured on vs off: README
//!   ("Where the kills' tail comes from").
//! - **Rule 15, a stance makes up a deep slowdown** (`make-up-slowdown`, ours): in the steady
//!   tripod the rear legs go by distance (they lift off at their PEP: nobody behind them
//!   promotes them), the middle and front legs by events (rules 2 and 3 promote them as the
//!   legs behind them touch down, which happens a swing's duration after those lifted off,
//!   whatever the body's speed). When the governor slows the body deeply, a rear leg's stance
//!   takes longer while its half-mates' lift-offs do not move, so the half splits: measured
//!   at 0.15 m/s (seed 0), the governor held the body at 0.13-0.5 of the walk's speed for
//!   0.45 s of the first step, L3 then lifted off 0.19 s after its half-mates L1 and R2
//!   (0.09 s in the steady gait), its neighbours waited for it, and the lags took two more
//!   cycles to die out (steady after 2.6 cycles). So a stance that saw the governor's scale
//!   fall below [`DEEP_SLOWDOWN_SCALE`] ends as if the body had not slowed: its PEP moves
//!   forwards by the ground the slowing cost it (sum over its ticks of (1 - scale) x the
//!   walk's speed x dt), within `max_forward_shift` with the promotions. Every leg does this
//!   (a promoted leg is past its PEP anyway when rule 1 lets it go); the rear limit of rule
//!   1, and so the governor's held-back room, does not move. Shallow slowdowns (the steady
//!   gait's dips at each exchange of halves, 0.86-0.97) change nothing, so the steady gait is
//!   as it was. Not in a stance that saw a fault (a disturbance, rule 11, or an observed
//!   leg missing): there the slowing waits for a missing leg, and the legs should wait with
//!   it (rule 12) rather than step on time (measured, 100 kills: median 0.60 -> 0.74 cycles
//!   with the ground made up there too). Measured on vs off: README ("Results: the paper's
//!   experiment over many starts").
//! - **Rule 16, each foot's stride in proportion to its speed** (`stride-to-speed`, ours): the
//!   paper gives every leg the same stride S. Walking straight every foot moves at the body's
//!   speed, so every stance lasts S / v; on a curve the feet on the inside move slower than
//!   those outside (radius 0.5 m: at a quarter of their speed), a stance of S lasts longer
//!   there, and the legs cannot share one period: measured, the inner legs stepped once for
//!   every two steps of the outer ones, steady but two to one. Our reading of how a leg should
//!   choose its stride where the paper is silent, as insects turning shorten their inner
//!   steps: the walk's stride (S, lengthened at speed, `gaits::free_gait_stride`) belongs to
//!   the fastest foot, and my stride is that times my foot's speed over the fastest foot's;
//!   so are the other distances along my stride, the promotions (rules 2 and 3), their limit
//!   and the minimum stance stroke, which are times at my foot's speed (with a fixed 5 cm
//!   minimum stroke the inner middle leg of the 0.5 m curve, striding 2 cm, still stood
//!   through two of the others' steps). Every stance then lasts as long, and rule 13's slots
//!   are the same at every foot. Every
//!   leg knows the body command and where all the feet stand ([`Footprint`]), so this is
//!   local. Walking straight or sideways every foot is the fastest: nothing changes there.
//!   Measured on vs off: README ("Walking in other directions").
//! - **Rule 17, a first step late for its half lands with it** (`land-with-my-half`, ours):
//!   a leg killed shortly before its turn to lift off misses it: its half-mates lift off on
//!   time, its new incarnation about 0.25 s later, and with a whole swing of its own it
//!   lands that much after them. Its neighbours are the other half; rule 1 holds them until
//!   it lands, so the whole gait slips by the lateness once, and every leg's period across
//!   the slip is off by more than the convergence metric's 5 % (measured, 100 kills at
//!   0.1 m/s: every kill healing in more than a cycle was of this kind or a newcomer
//!   finishing its predecessor's swing, rule 14, late the same way; seed 2, R3 killed 0.24 s
//!   before its turn, lifted off 0.29 s after its half-mates, the other half 0.26 s late,
//!   steady again after 1.08 cycles). Now a first step that lifts off while legs of its half
//!   are in the air, and not as their swing began (that is rule 8's join), plans its swing to
//!   land when the last of them lands: what their swings have left, read from the phase and
//!   progress they publish (`trajectory::SwingTiming`; every leg plans its swings alike), at
//!   most twice a swing's speed ([`CATCH_UP_SHARE`]; over 100 kills the joints' fastest was
//!   3.2 rad/s, 1.6 without the rule, of their 6 rad/s limit). So does a newcomer finishing its predecessor's swing (rule 14).
//!   A first step that catches up lands with its half and is not out of turn (rule 11); one
//!   that cannot quite lands as soon as it can, and is. In the steady gait no leg makes a
//!   first step, so it is as it was; nor did any random start we ran change. Measured on vs
//!   off: README ("Faults and healing": 100 kills, 0.51 / 1.00 / 1.42 -> 0.52 / 0.93 / 1.00
//!   cycles median / p95 / max). Made worse: turning in place at 0.3 rad/s from the nominal
//!   pose, a tangle of urgent first steps, 3.80 -> 5.73 cycles.
//! - **A neighbour whose state is missing** (dead, restarting, or not started yet) is
//!   treated deliberately as a leg that gives no support: for rule 1 it counts like a
//!   swinging neighbour (my PEP moves to my rear limit, and I do not lift off unless I am
//!   urgent), because lifting off next to it could leave two adjacent feet off the ground;
//!   it requests nothing, and it is skipped as a promotion target (rules 2 and 3), since it
//!   cannot step. When its new incarnation publishes again it takes part as before.

use schemas::{LegId, LegPhase, LegState, Travel};

use crate::trajectory::SwingTiming;

/// A rule that can be switched off (`--disable-rule NAME`): the readings above say what
/// each does. Its name, number and one-line description all come from here.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Rule {
    Inhibition,
    LiftOffPromotion,
    TouchDownPromotion,
    /// Rule 4 lives in the trajectory's buffers: off means swings without buffers.
    VelocityMatching,
    SearchInhibition,
    LoadSeeking,
    Elevator,
    FirstStepJoin,
    FirstStepWait,
    FirstStepYield,
    Recoordination,
    WaitForMyHalf,
    FirstStepWave,
    FinishSwing,
    MakeUpSlowdown,
    StrideToSpeed,
    LandWithMyHalf,
}

impl Rule {
    pub const ALL: [Rule; 17] = [
        Rule::Inhibition,
        Rule::LiftOffPromotion,
        Rule::TouchDownPromotion,
        Rule::VelocityMatching,
        Rule::SearchInhibition,
        Rule::LoadSeeking,
        Rule::Elevator,
        Rule::FirstStepJoin,
        Rule::FirstStepWait,
        Rule::FirstStepYield,
        Rule::Recoordination,
        Rule::WaitForMyHalf,
        Rule::FirstStepWave,
        Rule::FinishSwing,
        Rule::MakeUpSlowdown,
        Rule::StrideToSpeed,
        Rule::LandWithMyHalf,
    ];

    /// The rule's number in the readings above (1-17).
    pub fn number(self) -> usize {
        self as usize + 1
    }

    /// The name `--disable-rule` takes.
    pub fn name(self) -> &'static str {
        match self {
            Rule::Inhibition => "inhibition",
            Rule::LiftOffPromotion => "lift-off-promotion",
            Rule::TouchDownPromotion => "touch-down-promotion",
            Rule::VelocityMatching => "velocity-matching",
            Rule::SearchInhibition => "search-inhibition",
            Rule::LoadSeeking => "load-seeking",
            Rule::Elevator => "elevator",
            Rule::FirstStepJoin => "first-step-join",
            Rule::FirstStepWait => "first-step-wait",
            Rule::FirstStepYield => "first-step-yield",
            Rule::Recoordination => "recoordination",
            Rule::WaitForMyHalf => "wait-for-my-half",
            Rule::FirstStepWave => "first-step-wave",
            Rule::FinishSwing => "finish-swing",
            Rule::MakeUpSlowdown => "make-up-slowdown",
            Rule::StrideToSpeed => "stride-to-speed",
            Rule::LandWithMyHalf => "land-with-my-half",
        }
    }

    /// What the rule does, in one line (for help texts).
    pub fn summary(self) -> &'static str {
        match self {
            Rule::Inhibition => "a swinging neighbour holds my lift-off back (and the stability guard)",
            Rule::LiftOffPromotion => "a neighbour lifting off moves my PEP forward",
            Rule::TouchDownPromotion => "a neighbour touching down moves my PEP forward",
            Rule::VelocityMatching => "the swing's buffers match the foot's speed to the ground's",
            Rule::SearchInhibition => "a neighbour searching for the ground is no support",
            Rule::LoadSeeking => "a stance foot that feels no ground presses down",
            Rule::Elevator => "a swinging foot stopped by a riser rises over it",
            Rule::FirstStepJoin => "a first step joins my half's swing",
            Rule::FirstStepWait => "a first step waits while the other half swings",
            Rule::FirstStepYield => "of two diagonal first steps at once, the front one yields",
            Rule::Recoordination => "a leg coming back or a new command makes the next step a first step",
            Rule::WaitForMyHalf => "a leg of my half waiting for a missing or searching neighbour holds me back",
            Rule::FirstStepWave => "at a wave's speed a first step waits for the leg behind it to land",
            Rule::FinishSwing => "a new incarnation with its foot in the air far from its AEP swings on to it",
            Rule::MakeUpSlowdown => "after a deep slowdown of the body a stance ends as if the body had not slowed",
            Rule::StrideToSpeed => "on a curve each foot's stride is in proportion to its speed, so every stance lasts as long",
            Rule::LandWithMyHalf => "a first step that misses its half's lift-off swings faster to land with it",
        }
    }

    fn bit(self) -> u32 {
        1 << self as u32
    }
}

impl std::fmt::Display for Rule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A rule name that is none of [`Rule::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown rule {name:?}: allowed are {}", Rule::ALL.map(Rule::name).join(", "))]
pub struct UnknownRule {
    pub name: String,
}

impl std::str::FromStr for Rule {
    type Err = UnknownRule;

    fn from_str(name: &str) -> Result<Rule, UnknownRule> {
        let name = name.trim();
        Rule::ALL.into_iter().find(|rule| rule.name() == name).ok_or_else(|| UnknownRule { name: name.to_string() })
    }
}

/// Which rules are on (all, normally; switching one off is an experiment).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RuleSwitches {
    /// One bit per [`Rule`] that is off.
    off: u32,
}

impl RuleSwitches {
    pub const ALL_ON: RuleSwitches = RuleSwitches { off: 0 };

    pub fn is_on(self, rule: Rule) -> bool {
        self.off & rule.bit() == 0
    }

    /// These switches with `rule` off.
    pub fn without(self, rule: Rule) -> RuleSwitches {
        RuleSwitches { off: self.off | rule.bit() }
    }

    /// These switches with `rule` on or off.
    pub fn with(self, rule: Rule, on: bool) -> RuleSwitches {
        if on { RuleSwitches { off: self.off & !rule.bit() } } else { self.without(rule) }
    }

    /// The rules that are off, in their order.
    pub fn disabled_rules(self) -> Vec<Rule> {
        Rule::ALL.into_iter().filter(|&rule| !self.is_on(rule)).collect()
    }

    /// The names of the rules that are off.
    pub fn disabled_names(self) -> Vec<&'static str> {
        self.disabled_rules().into_iter().map(Rule::name).collect()
    }

    /// The names of the rules that are off, comma-separated (empty when all are on).
    pub fn disabled(self) -> String {
        self.disabled_names().join(",")
    }

    /// All rules on except `off`.
    pub fn all_on_but(off: &[Rule]) -> RuleSwitches {
        off.iter().fold(RuleSwitches::ALL_ON, |switches, &rule| switches.without(rule))
    }

    /// All rules on except the comma-separated names in `text` (empty: all on).
    pub fn all_on_except(text: &str) -> Result<RuleSwitches, UnknownRule> {
        let off = text.split(',').filter(|n| !n.trim().is_empty()).map(str::parse).collect::<Result<Vec<Rule>, _>>()?;
        Ok(RuleSwitches::all_on_but(&off))
    }
}

/// What one leg knows about the others on this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observations {
    /// State of each leg (by index) of the previous tick; `None` when missing.
    pub latest: [Option<LegState>; 6],
    /// Phase of each leg one observation earlier (`Unknown` when missing).
    pub before: [LegPhase; 6],
    /// How long each leg has been held back by a swing (`LegState::held_by_swing`), since
    /// this leg saw the hold begin (s); `None` when it is not held, or this leg did not see
    /// the hold begin (the other was missing, or this leg is new).
    pub held_for: [Option<f64>; 6],
    /// Which way the body travels (from the body command): the hierarchy runs along it.
    pub travel: Travel,
}

impl Observations {
    pub fn none() -> Observations {
        Observations { latest: [None; 6], before: [LegPhase::Unknown; 6], held_for: [None; 6], travel: Travel::Forward }
    }

    pub fn phase(&self, leg: LegId) -> LegPhase {
        self.latest[leg.index()].map_or(LegPhase::Unknown, |s| s.phase())
    }

    fn started_swing(&self, leg: LegId) -> bool {
        self.phase(leg).is_swing() && !self.before[leg.index()].is_swing()
    }

    fn touched_down(&self, leg: LegId) -> bool {
        self.phase(leg) == LegPhase::Stance && self.before[leg.index()].is_swing()
    }
}

/// Rule 1: is an adjacent leg not supporting the body: swinging, missing (dead), or (rule 5,
/// when `search_inhibits`) searching for the ground?
pub fn neighbour_not_supporting(me: LegId, seen: &Observations, search_inhibits: bool) -> bool {
    held_by_swing(me, seen) || waiting_for_support(me, seen, search_inhibits)
}

/// Does an adjacent leg swing (lift-off, swing or touch-down; a search is no swing)? Rule 1
/// then holds me back, and I publish it (`LegState::held_by_swing`) for rules 8-10.
pub fn held_by_swing(me: LegId, seen: &Observations) -> bool {
    me.neighbours().into_iter().any(|n| matches!(seen.phase(n), LegPhase::LiftOff | LegPhase::Swing | LegPhase::TouchDown))
}

/// Rule 8 joins a swing of my half only this soon after it began, as a fraction of a swing's
/// duration (a tenth: the halves of the tripod-like gait lift off about that far apart).
pub const JOIN_WINDOW: f64 = 0.1;

/// Rule 8: did a neighbour begin to be held back by a swing at most `window` (s) ago? The
/// swinging leg is then two steps from me, in my half of the legs, and has just lifted off.
pub fn my_half_began_to_swing(me: LegId, seen: &Observations, window: f64) -> bool {
    began_to_be_held(me.neighbours(), seen, window)
}

/// Did one of `legs` begin to be held back by a swing at most `window` (s) ago?
fn began_to_be_held(legs: Vec<LegId>, seen: &Observations, window: f64) -> bool {
    legs.into_iter().any(|leg| seen.held_for[leg.index()].is_some_and(|held| held <= window))
}

/// Rule 11: is a neighbour held back by a swing? The swinging leg is then two steps from me,
/// in my half of the legs.
pub fn my_half_swinging(me: LegId, seen: &Observations) -> bool {
    me.neighbours().into_iter().any(|n| published_held_by_swing(n, seen))
}

/// Is `leg` in stance and held back by a swing, by its published state?
pub fn published_held_by_swing(leg: LegId, seen: &Observations) -> bool {
    seen.latest[leg.index()].is_some_and(|s| s.phase() == LegPhase::Stance && s.held_by_swing)
}

/// Rules 1 and 12: is a neighbour not supporting without swinging: missing, or (with rule 5)
/// searching for the ground? If I am past my PEP, I publish that I wait for it.
pub fn waiting_for_support(me: LegId, seen: &Observations, search_inhibits: bool) -> bool {
    me.neighbours().into_iter().any(|n| match seen.phase(n) {
        LegPhase::Unknown => true,
        LegPhase::Search => search_inhibits,
        _ => false,
    })
}

/// Rule 12: does a neighbour wait for support (perhaps mine: I was missing or searching)?
pub fn a_neighbour_waiting(me: LegId, seen: &Observations) -> bool {
    me.neighbours().into_iter().any(|n| published_waiting_for_support(n, seen))
}

/// Rule 12: does a leg two steps away, in my half, wait for a neighbour's support?
pub fn my_half_waiting(me: LegId, seen: &Observations) -> bool {
    two_steps_away(me).into_iter().any(|leg| published_waiting_for_support(leg, seen))
}

/// Is `leg` in stance and waiting for a neighbour's support, by its published state?
fn published_waiting_for_support(leg: LegId, seen: &Observations) -> bool {
    seen.latest[leg.index()].is_some_and(|s| s.phase() == LegPhase::Stance && s.waiting_for_support)
}

/// Rules 9 and 10: is a leg two steps away held back by a swing? The swinging leg is then in
/// the other half: not me, and not a neighbour of mine unless rule 1 holds me too.
pub fn other_half_swinging(me: LegId, seen: &Observations) -> bool {
    two_steps_away(me).into_iter().any(|leg| published_held_by_swing(leg, seen))
}

/// Rule 10: in a clash of first swings (two diagonally opposite legs lifting off on the same
/// tick) the front one of the two along the travel yields; the rear one swings on. Spinning,
/// the two stand equally far back along their own sides' travels: the right one yields (as
/// the handshake lets the left one go first).
pub fn yields_in_a_clash(me: LegId, travel: Travel) -> bool {
    match me.segment() {
        schemas::Segment::Middle => false,
        _ => seniority(me, travel) < seniority(diagonal(me), travel),
    }
}

/// The front or rear leg diagonally opposite a front or rear leg (L1 <-> R3, R1 <-> L3).
fn diagonal(corner: LegId) -> LegId {
    let segment = match corner.segment() {
        schemas::Segment::Front => schemas::Segment::Rear,
        _ => schemas::Segment::Front,
    };
    LegId::at(corner.side().opposite(), segment)
}

/// The legs two steps from `me` (a neighbour's neighbours, neither `me` nor my neighbours):
/// my half of the legs. Only those I observe; they suffice (see the module docs).
fn two_steps_away(me: LegId) -> Vec<LegId> {
    let neighbours = me.neighbours();
    me.observed_legs()
        .into_iter()
        .filter(|leg| !neighbours.contains(leg) && leg.neighbours().iter().any(|n| neighbours.contains(n)))
        .collect()
}

/// Rule 17: how long the swing of my half has left: the most that any observed leg of my
/// half (two steps away) that is in the air has left of its swing, read from its published
/// phase and progress as a swing of `timing` (every leg plans its swings alike); `None`
/// when none of them is in the air.
pub fn my_half_swing_left(me: LegId, seen: &Observations, timing: SwingTiming) -> Option<f64> {
    two_steps_away(me)
        .into_iter()
        .filter_map(|leg| seen.latest[leg.index()])
        .filter_map(|state| timing.left(state.phase(), state.progress))
        .reduce(f64::max)
}

/// Rule 17: a swing made shorter to land with its half takes at least this share of its
/// own duration (at most twice its speed; the joints stay within their limit, see the
/// module docs).
pub const CATCH_UP_SHARE: f64 = 0.5;

/// Rule 17: how long a swing that would take `natural` (s) lasts to end with my half's,
/// which has `left` (s): `left`, or as close to it as [`CATCH_UP_SHARE`] allows; `None` if
/// it lands in time as it is.
pub fn catch_up_duration(natural: f64, left: f64) -> Option<f64> {
    (left < natural).then(|| left.max(CATCH_UP_SHARE * natural))
}

/// Rule 17: does a swing that would take `natural` (s) land with my half's, which has `left`
/// (s), when it catches up? (Else it lands late, and rule 11 counts it out of turn.)
pub fn lands_with_my_half(natural: f64, left: f64) -> bool {
    left >= CATCH_UP_SHARE * natural
}

/// Rule 13: a steady gait with at least this many swing slots per cycle is a wave.
pub const WAVE_SLOTS: f64 = 2.5;

/// Rule 13: up to this many slots per cycle the wave's last first step (slot 3) would come a
/// cycle after its first (slot 0): it steps in slot 0 instead.
pub const FOLDED_WAVE_SLOTS: f64 = 3.05;

/// Rule 13: the swing slots of the steady gait's cycle at this stance `speed`: its cycle is
/// t_swing + stride / speed and its swings follow each other one t_swing apart, so a cycle
/// has stride / (speed t_swing) + 1 slots (2 for the tripod, 3 for the tetrapod, 6 for the
/// pentapod-like wave of the paper's Table 2). Zero for a standing body.
pub fn swing_slots(stride: f64, speed: f64, t_swing: f64) -> f64 {
    if speed > 0.0 { stride / (speed * t_swing) + 1.0 } else { 0.0 }
}

/// Where the feet stand, for telling which way each side travels and how fast the fastest
/// foot moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// Every leg's nominal foot (body frame, by leg index).
    pub nominal_feet: [[f64; 3]; 6],
    /// How far the feet stand either side of the body's centre line (m; a middle leg's
    /// nominal foot).
    pub side_width: f64,
    /// The nominal feet's mean distance from the body's centre (m): turning in place at a
    /// yaw rate w, the feet move at about w times this.
    pub turn_radius: f64,
}

impl Footprint {
    pub fn of(robot: &schemas::RobotDescription) -> Footprint {
        let distance = |leg: LegId| {
            let [x, y, _] = robot.nominal_foot(leg);
            x.hypot(y)
        };
        Footprint {
            nominal_feet: LegId::ALL.map(|leg| robot.nominal_foot(leg)),
            side_width: robot.nominal_foot(LegId::L2)[1].abs(),
            turn_radius: LegId::ALL.into_iter().map(distance).sum::<f64>() / LegId::ALL.len() as f64,
        }
    }
}

impl Footprint {
    /// Rule 16: the ground speed of the fastest nominal foot under `body`'s command (m/s).
    pub fn fastest_ground_speed(&self, body: &schemas::BodyCommand) -> f64 {
        let speed = |foot: &[f64; 3]| crate::trajectory::ground_stance_velocity(body, &(*foot).into()).norm();
        self.nominal_feet.iter().map(speed).fold(0.0, f64::max)
    }
}

/// Rule 16: how much of the walk's stride is mine, my foot's speed over the fastest foot's
/// (exactly 1 for the fastest foot, and for every foot walking straight). Every distance
/// along my stride scales with it: the stride, the promotions and their limit, the minimum
/// stance stroke.
pub fn stride_scale(my_speed: f64, fastest_speed: f64) -> f64 {
    if fastest_speed > 0.0 { my_speed / fastest_speed } else { 1.0 }
}

/// Which way each side travels for the rules' hierarchy (see `schemas::Travel`): along the
/// body, or each side its own way when the body turns tighter than it is wide. Each side's
/// own order is our reading for a tripod's two halves (rules 8-10): where the turn's steady
/// gait is a wave instead (feet moving at `|yaw_rate| * turn_radius`, slow enough for
/// [`WAVE_SLOTS`] slots), both sides keep the body's order, because rule 13 makes the
/// hindmost pair each other's wave predecessors, and spinning the two hindmost legs stand
/// diagonally apart (measured, turning in place at 0.1 rad/s, tetrapod-like, four random
/// starts: 4.1-6.1 cycles with each side's order, 0.8-2.9 with the body's). Every leg
/// computes this from the same body command and robot, so all agree.
pub fn travel(body: &schemas::BodyCommand, footprint: Footprint, gait: &schemas::GaitSpec) -> Travel {
    let travel = Travel::of_walk(body.forward_velocity, body.yaw_rate, footprint.side_width);
    if !matches!(travel, Travel::Spin { .. }) {
        return travel;
    }
    // The walk's speed at the feet, not the governed body's (see rule 13).
    let speed = (body.yaw_rate * footprint.turn_radius).abs() / body.governor_scale.max(MIN_WALK_SCALE);
    let stride = crate::gaits::free_gait_stride(gait.stride, gait.max_stride, speed, gait.t_swing);
    if swing_slots(stride, speed, gait.t_swing) >= WAVE_SLOTS { Travel::Forward } else { travel }
}

/// Below this governor scale the command says nothing about the walk's speed.
const MIN_WALK_SCALE: f64 = 1e-3;

/// Rule 13: did a leg two steps away begin to be held back by a swing at most `window` (s)
/// ago? For a foremost leg not held itself, the swing is its diagonal hindmost leg's.
pub fn other_half_began_to_swing(me: LegId, seen: &Observations, window: f64) -> bool {
    began_to_be_held(two_steps_away(me), seen, window)
}

/// Rule 13: the leg whose touch-down is my turn in a wave: the ipsilateral leg behind me
/// along the travel; for the hindmost pair, each other.
pub fn wave_predecessor(me: LegId, travel: Travel) -> LegId {
    me.behind(travel).unwrap_or(me.contralateral())
}

/// Rule 13: did my wave predecessor touch down on this tick?
pub fn my_wave_predecessor_touched_down(me: LegId, seen: &Observations) -> bool {
    seen.touched_down(wave_predecessor(me, seen.travel))
}

/// Rule 11: the stride axis turning by more than this (deg) is a new walk.
pub const RECOORDINATION_TURN_DEG: f64 = 45.0;

/// Rule 11: has an observed leg come back since the previous tick: a state with another
/// incarnation than before, or a state where there was none? `incarnations_before` holds the
/// incarnation each leg published the tick before (`None`: no state).
pub fn a_leg_came_back(seen: &Observations, incarnations_before: &[Option<u32>; 6]) -> bool {
    seen.latest.iter().zip(incarnations_before).any(|(now, before)| match (now, before) {
        (Some(state), Some(incarnation)) => state.incarnation != *incarnation,
        (Some(_), None) => true,
        (None, _) => false,
    })
}

/// Rule 11: the latest disturbance I know of after this tick: the highest number I or my
/// observed legs published, raised by one if I `saw` a disturbance myself. Legs that see
/// the same disturbance see it on the same tick (a new state or command reaches them all at
/// once), so they raise it to the same number.
pub fn latest_disturbance(mine: u32, seen: &Observations, saw: bool) -> u32 {
    let heard = seen.latest.iter().flatten().map(|s| s.disturbance).fold(mine, u32::max);
    if saw { heard + 1 } else { heard }
}

/// A walk at one foot: its unit stride axis along the ground, the body's travel, and the
/// swing slots of the steady gait at the walk's speed ([`swing_slots`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Walk {
    pub axis: nalgebra::Vector3<f64>,
    pub travel: Travel,
    pub swing_slots: f64,
}

/// Rule 11: a change of the walk's speed that changes the steady gait's swing slots by at
/// least this many is a new walk (0.1 -> 0.05 m/s: 2 -> 3, tripod to tetrapod).
pub const RECOORDINATION_SLOT_CHANGE: f64 = 0.5;

/// Rule 15: the governor's scale below which a slowdown is deep (the steady gait's dips at
/// each exchange of halves go to 0.86-0.97; a first step from a bad start to 0.1-0.3).
pub const DEEP_SLOWDOWN_SCALE: f64 = 0.5;

/// Rule 15: the ground one stance has not covered because the governor slowed the body
/// (m along the stride, at the walk's speed), and whether the slowdown was deep.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SlowdownLoss {
    pub lost: f64,
    pub deep: bool,
    /// A fault was seen in this stance: nothing is made up.
    pub forgone: bool,
}

impl SlowdownLoss {
    /// After one control period `dt` of stance with the body at `scale` of the walk's speed
    /// `walk_speed` (m/s).
    pub fn after_tick(self, scale: f64, walk_speed: f64, dt: f64) -> SlowdownLoss {
        SlowdownLoss {
            lost: self.lost + (1.0 - scale).max(0.0) * walk_speed * dt,
            deep: self.deep || scale < DEEP_SLOWDOWN_SCALE,
            ..self
        }
    }

    /// After a tick on which a fault was seen.
    pub fn forgo(self) -> SlowdownLoss {
        SlowdownLoss { forgone: true, ..self }
    }

    /// How far the PEP moves forward: the ground lost, once the slowdown was deep.
    pub fn made_up(self) -> f64 {
        if self.deep && !self.forgone { self.lost } else { 0.0 }
    }
}

/// Rule 11: is the walk commanded `now` another walk than `before`: the travel reversed,
/// the stride axis turned by more than [`RECOORDINATION_TURN_DEG`], or the speed changed
/// the steady gait (its slots by [`RECOORDINATION_SLOT_CHANGE`])?
pub fn a_new_walk(before: Walk, now: Walk) -> bool {
    now.travel != before.travel
        || before.axis.dot(&now.axis) < RECOORDINATION_TURN_DEG.to_radians().cos()
        || (now.swing_slots - before.swing_slots).abs() >= RECOORDINATION_SLOT_CHANGE
}

/// Rule 7: does the ground reaction `force` on a swinging foot (body frame) push it back
/// against its swing `direction` (unit, horizontal) more than it holds it up?
pub fn stopped_from_the_front(force: &[f64; 3], direction: &nalgebra::Vector3<f64>) -> bool {
    let against = -(force[0] * direction.x + force[1] * direction.y);
    against > force[2].max(0.0)
}

/// Rule 1's stability guard: the signed distance (m) from the centre of mass (body origin)
/// to the support edge left when `me` (foot at `my_foot`, body frame) lifts off: the line
/// through my two hull neighbours' feet, negative if the centre of mass would be outside.
/// `None` if a neighbour's state is missing or it is not in stance: then the rest of the
/// polygon is unknown and the guard does not apply.
///
/// The rest of the support lies on the side of that line where the legs across the body
/// stand: the side of the point opposite my foot through the body's centre. (Not "the side
/// away from my foot": walking straight my foot bulges the polygon beyond the line, but
/// turning, a middle foot can stand inside the line of its front and rear neighbours, and
/// lifting it loses no support at all. Read the other way, turning in place held the middle
/// legs back so long that they stepped once for every two steps of the others.)
///
/// The guard looks at the moment of lift-off only. Predicting the end of the swing (the
/// neighbours' feet drift back meanwhile) was tried and made legs wait until their rear
/// limit, which is worse; the body agent's speed governor covers the drift instead.
pub fn support_margin_without(me: LegId, my_foot: [f64; 3], seen: &Observations) -> Option<f64> {
    let [a, b] = hull_neighbours(me);
    let foot_of = |leg: LegId| seen.latest[leg.index()].filter(|s| s.phase() == LegPhase::Stance).map(|s| [s.foot[0], s.foot[1]]);
    let (a, b) = (foot_of(a)?, foot_of(b)?);
    let me = [my_foot[0], my_foot[1]];
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let length = dx.hypot(dy);
    if length < 1e-9 {
        return None;
    }
    // Signed distance of a point from line a-b (positive to its left).
    let side = |p: [f64; 2]| (dx * (p[1] - a[1]) - dy * (p[0] - a[0])) / length;
    let (origin, rest_of_support) = (side([0.0, 0.0]), side([-me[0], -me[1]]));
    if origin * rest_of_support > 0.0 { Some(origin.abs()) } else { Some(-origin.abs()) }
}

/// The two legs whose feet border mine on the support polygon of a standing hexapod.
fn hull_neighbours(me: LegId) -> [LegId; 2] {
    match (me.ipsilateral_front(), me.ipsilateral_rear()) {
        (Some(front), Some(rear)) => [front, rear],
        (None, Some(rear)) | (Some(rear), None) => [me.contralateral(), rear],
        (None, None) => unreachable!("every leg has an ipsilateral neighbour"),
    }
}

/// Rule 1's handshake: does an adjacent leg that also requested to lift off have priority
/// over me? `mine` is my own state of the previous tick.
pub fn must_yield(me: LegId, mine: &LegState, seen: &Observations) -> bool {
    me.neighbours().into_iter().any(|n| match seen.latest[n.index()] {
        Some(other) if other.swing_request && other.phase() == LegPhase::Stance => {
            priority_key(n, &other, seen.travel) > priority_key(me, mine, seen.travel)
        }
        _ => false,
    })
}

/// Ordering of lift-off requests: further through stance first, then by [`seniority`].
fn priority_key(leg: LegId, state: &LegState, travel: Travel) -> (f64, u8, u8) {
    let (rank_segment, rank_side) = seniority(leg, travel);
    (state.progress, rank_segment, rank_side)
}

/// Which of two legs goes first where nothing else decides (rule 1's handshake, rule 10's
/// clash): the one further back along its side's travel, then the left one. Higher first.
fn seniority(leg: LegId, travel: Travel) -> (u8, u8) {
    (leg.hindmost_rank(travel), u8::from(leg.side() == schemas::Side::Left))
}

/// Rules 2 and 3: the forward PEP shift that promoters' events on this tick give me.
pub fn promotion(me: LegId, seen: &Observations, switches: RuleSwitches, lift_off_shift: f64, touch_down_shift: f64) -> f64 {
    let mut shift = 0.0;
    for (promoter, my_priority) in me.promoters(seen.travel) {
        let chosen = || chosen_target(promoter, seen, my_priority);
        if switches.is_on(Rule::LiftOffPromotion) && seen.started_swing(promoter) && chosen() {
            shift += lift_off_shift;
        }
        if switches.is_on(Rule::TouchDownPromotion) && seen.touched_down(promoter) && chosen() {
            shift += touch_down_shift;
        }
    }
    shift
}

/// Whether `promoter`'s promotion goes to me: every target ranked above me is not in stance
/// (swinging, or missing). I count myself as in stance (only stance legs are promoted).
fn chosen_target(promoter: LegId, seen: &Observations, my_priority: usize) -> bool {
    promoter.promotion_targets(seen.travel).into_iter().take(my_priority).all(|higher| seen.phase(higher) != LegPhase::Stance)
}

#[cfg(test)]
mod tests {
    use super::*;
    use LegId::*;

    fn state(leg: LegId, phase: LegPhase) -> LegState {
        LegState { leg: leg as u8, phase: phase as u8, ..LegState::default() }
    }

    fn seen(latest: &[(LegId, LegPhase)], before: &[(LegId, LegPhase)]) -> Observations {
        let mut o = Observations::none();
        for &(leg, phase) in latest {
            o.latest[leg.index()] = Some(state(leg, phase));
        }
        for &(leg, phase) in before {
            o.before[leg.index()] = phase;
        }
        o
    }

    #[test]
    fn turning_in_place_each_side_has_its_own_rear_where_the_gait_is_two_halves_but_not_in_a_wave() {
        let robot = schemas::RobotDescription::default_robot();
        let footprint = Footprint::of(&robot);
        let turning = |yaw_rate| schemas::BodyCommand { yaw_rate, governor_scale: 1.0, ..Default::default() };
        assert_eq!(travel(&turning(0.2), footprint, &robot.gait), Travel::Spin { backward: schemas::Side::Left });
        assert_eq!(travel(&turning(-0.3), footprint, &robot.gait), Travel::Spin { backward: schemas::Side::Right });
        // Slow enough for rule 13's wave: the body's order.
        assert_eq!(travel(&turning(0.1), footprint, &robot.gait), Travel::Forward);
        let walking = schemas::BodyCommand { forward_velocity: 0.1, yaw_rate: 0.1, governor_scale: 1.0, ..Default::default() };
        assert_eq!(travel(&walking, footprint, &robot.gait), Travel::Forward);
    }

    #[test]
    fn on_a_curve_each_foot_strides_in_proportion_to_its_speed_so_every_stance_lasts_as_long() {
        let robot = schemas::RobotDescription::default_robot();
        let footprint = Footprint::of(&robot);
        let speed_at = |body: &schemas::BodyCommand, leg: LegId| {
            crate::trajectory::ground_stance_velocity(body, &robot.nominal_foot(leg).into()).norm()
        };
        // Radius 0.5 m, turning left: the left feet are the inner ones.
        let curve = schemas::BodyCommand { forward_velocity: 0.05, yaw_rate: 0.1, governor_scale: 1.0, ..Default::default() };
        let fastest = footprint.fastest_ground_speed(&curve);
        let stride = |leg| 0.1 * stride_scale(speed_at(&curve, leg), fastest);
        for leg in LegId::ALL {
            assert!((stride(leg) / speed_at(&curve, leg) - 0.1 / fastest).abs() < 1e-12, "{leg}'s stance lasts as long");
        }
        assert!(stride(L2) < 0.5 * stride(R2), "{} against {}", stride(L2), stride(R2));
        // Walking straight every foot is the fastest: the walk's stride, exactly.
        let straight = schemas::BodyCommand { forward_velocity: 0.1, governor_scale: 1.0, ..Default::default() };
        let fastest = footprint.fastest_ground_speed(&straight);
        assert!(LegId::ALL.into_iter().all(|leg| stride_scale(speed_at(&straight, leg), fastest) == 1.0));
    }

    #[test]
    fn rule_1_sees_only_adjacent_swings() {
        let all_standing =
            [(L1, LegPhase::Stance), (L2, LegPhase::Stance), (L3, LegPhase::Stance), (R1, LegPhase::Stance), (R3, LegPhase::Stance)];
        let mut latest = all_standing.to_vec();
        latest.push((R2, LegPhase::Swing));
        let o = seen(&latest, &[]);
        assert!(neighbour_not_supporting(L2, &o, true));
        assert!(neighbour_not_supporting(R1, &o, true));
        assert!(!neighbour_not_supporting(L1, &o, true));
        assert!(!neighbour_not_supporting(L3, &o, true));
    }

    #[test]
    fn a_dead_neighbour_inhibits_like_a_swinging_one() {
        // R2 is dead: no state. Its neighbours R1, R3 and L2 wait; the others do not.
        let o = seen(
            &[(L1, LegPhase::Stance), (L2, LegPhase::Stance), (L3, LegPhase::Stance), (R1, LegPhase::Stance), (R3, LegPhase::Stance)],
            &[],
        );
        for leg in [R1, R3, L2] {
            assert!(neighbour_not_supporting(leg, &o, true), "{leg}");
        }
        for leg in [L1, L3] {
            assert!(!neighbour_not_supporting(leg, &o, true), "{leg}");
        }
    }

    #[test]
    fn a_searching_neighbour_inhibits_unless_rule_5_is_off() {
        let o = seen(
            &[
                (L1, LegPhase::Stance),
                (L2, LegPhase::Search),
                (L3, LegPhase::Stance),
                (R1, LegPhase::Stance),
                (R2, LegPhase::Stance),
                (R3, LegPhase::Stance),
            ],
            &[],
        );
        assert!(neighbour_not_supporting(L1, &o, true));
        assert!(!neighbour_not_supporting(L1, &o, false));
    }

    #[test]
    fn only_a_swinging_neighbour_holds_a_leg_back_by_a_swing() {
        assert!(held_by_swing(L2, &seen(&[(L1, LegPhase::Swing)], &[])));
        assert!(held_by_swing(L2, &seen(&[(L3, LegPhase::LiftOff)], &[])));
        assert!(!held_by_swing(L2, &seen(&[(L1, LegPhase::Search)], &[])), "a search is no swing");
        assert!(!held_by_swing(L2, &seen(&[], &[])), "nor is a missing neighbour");
        assert!(!held_by_swing(L2, &seen(&[(R1, LegPhase::Swing)], &[])), "R1 is not adjacent to L2");
    }

    fn held(leg: LegId) -> LegState {
        LegState { held_by_swing: true, ..state(leg, LegPhase::Stance) }
    }

    #[test]
    fn a_neighbour_held_by_a_swing_means_my_half_is_swinging() {
        // L1 swings: L2 and R1 are held. L3 and R2, two steps from L1, see their half swing.
        let mut o = Observations::none();
        o.latest[L2.index()] = Some(held(L2));
        o.latest[R1.index()] = Some(held(R1));
        o.held_for[L2.index()] = Some(0.01);
        o.held_for[R1.index()] = Some(0.01);
        assert!(my_half_began_to_swing(L3, &o, 0.1));
        assert!(my_half_began_to_swing(R2, &o, 0.1));
        assert!(!other_half_swinging(L3, &o) && !other_half_swinging(R2, &o));
        // R3 is in the other half: its neighbours L3 and R2 are not held.
        assert!(!my_half_began_to_swing(R3, &o, 0.1));
    }

    #[test]
    fn a_swing_of_my_half_that_began_long_ago_or_unseen_is_not_joined() {
        let mut o = Observations::none();
        o.latest[L2.index()] = Some(held(L2));
        o.held_for[L2.index()] = Some(0.3);
        assert!(!my_half_began_to_swing(L3, &o, 0.1), "too late to join");
        o.held_for[L2.index()] = None;
        assert!(!my_half_began_to_swing(L3, &o, 0.1), "not seen to begin");
    }

    #[test]
    fn a_first_step_late_for_its_half_swings_faster_to_land_with_it_but_at_most_twice_as_fast() {
        let timing = SwingTiming::new(1.0, (0.2, 0.2));
        // R3 (new) sees its half-mate L2 0.3 s into its swing: 0.7 s of it are left.
        let mut o = Observations::none();
        o.latest[L2.index()] = Some(LegState { progress: 0.1 / 0.6, ..state(L2, LegPhase::Swing) });
        let left = my_half_swing_left(R3, &o, timing).unwrap();
        assert!((left - 0.7).abs() < 1e-12, "{left}");
        assert_eq!(catch_up_duration(1.0, left), Some(left));
        assert!(lands_with_my_half(1.0, left));
        // 0.8 s into it, twice a swing's speed lands 0.3 s after it.
        assert_eq!(catch_up_duration(1.0, 0.2), Some(0.5));
        assert!(!lands_with_my_half(1.0, 0.2));
        // A swing short enough already (a newcomer near its AEP) is left as it is.
        assert_eq!(catch_up_duration(0.6, 0.7), None);
        // Legs of the other half (R3's neighbours R2 and L3) are no half of mine.
        let mut o = Observations::none();
        o.latest[R2.index()] = Some(state(R2, LegPhase::Swing));
        assert_eq!(my_half_swing_left(R3, &o, timing), None);
    }

    #[test]
    fn a_leg_two_steps_away_held_by_a_swing_means_the_other_half_is_swinging() {
        // R3 swings: R2 and L3 are held. L1 sees R2 held while its own neighbours are not:
        // its diagonal, in the other half, swings.
        let mut o = Observations::none();
        o.latest[R2.index()] = Some(held(R2));
        o.latest[L2.index()] = Some(state(L2, LegPhase::Stance));
        o.latest[R1.index()] = Some(state(R1, LegPhase::Stance));
        assert!(other_half_swinging(L1, &o));
        assert!(!my_half_began_to_swing(L1, &o, 0.1));
        // A leg held by a swing only counts while it stands.
        o.latest[R2.index()] = Some(LegState { held_by_swing: true, ..state(R2, LegPhase::Swing) });
        assert!(!other_half_swinging(L1, &o));
    }

    #[test]
    fn a_leg_of_my_half_waiting_for_a_missing_neighbour_holds_me_back() {
        // R3 is down: R2 waits for it. L1, two steps from R2, sees its half wait.
        let mut o = Observations::none();
        for leg in [L1, L2, L3, R1, R2] {
            o.latest[leg.index()] = Some(state(leg, LegPhase::Stance));
        }
        assert!(waiting_for_support(R2, &o, true), "R3 is missing");
        assert!(!waiting_for_support(R1, &o, true), "R1's neighbours are all there");
        o.latest[R2.index()] = Some(LegState { waiting_for_support: true, ..state(R2, LegPhase::Stance) });
        assert!(my_half_waiting(L1, &o));
        assert!(!my_half_waiting(R1, &o), "R2 is R1's neighbour, in the other half");
    }

    #[test]
    fn in_a_clash_of_diagonal_first_steps_the_front_leg_yields() {
        assert!(yields_in_a_clash(L1, Travel::Forward) && yields_in_a_clash(R1, Travel::Forward));
        assert!(!yields_in_a_clash(R3, Travel::Forward) && !yields_in_a_clash(L3, Travel::Forward));
        // Walking backwards the rear legs are in front.
        assert!(yields_in_a_clash(R3, Travel::Backward) && !yields_in_a_clash(L1, Travel::Backward));
    }

    #[test]
    fn a_cycle_has_two_slots_at_the_papers_speed_three_at_half_and_six_at_a_fifth_of_it() {
        assert!((swing_slots(0.1, 0.1, 1.0) - 2.0).abs() < 1e-12);
        assert!((swing_slots(0.1, 0.05, 1.0) - 3.0).abs() < 1e-12);
        assert!((swing_slots(0.1, 0.02, 1.0) - 6.0).abs() < 1e-12);
        assert_eq!(swing_slots(0.1, 0.0, 1.0), 0.0, "a standing body has no cycle");
        assert!(swing_slots(0.1, 0.1, 1.0) < WAVE_SLOTS && swing_slots(0.1, 0.05, 1.0) >= WAVE_SLOTS);
        assert!(swing_slots(0.1, 0.05, 1.0) <= FOLDED_WAVE_SLOTS && swing_slots(0.1, 0.02, 1.0) > FOLDED_WAVE_SLOTS);
    }

    #[test]
    fn a_wave_runs_from_rear_to_front_and_the_hindmost_pair_follow_each_other() {
        assert_eq!(wave_predecessor(L1, Travel::Forward), L2);
        assert_eq!(wave_predecessor(R2, Travel::Forward), R3);
        assert_eq!(wave_predecessor(L3, Travel::Forward), R3);
        assert_eq!(wave_predecessor(R3, Travel::Forward), L3);
        // Walking backwards the front legs are the hindmost.
        assert_eq!(wave_predecessor(L2, Travel::Backward), L1);
        assert_eq!(wave_predecessor(R1, Travel::Backward), L1);
        for leg in LegId::ALL {
            for travel in [Travel::Forward, Travel::Backward] {
                assert!(leg.observed_legs().contains(&wave_predecessor(leg, travel)), "{leg} must see its predecessor");
            }
        }
    }

    #[test]
    fn a_wave_turn_comes_with_the_predecessors_touch_down() {
        let o = seen(&[(L2, LegPhase::Stance)], &[(L2, LegPhase::TouchDown)]);
        assert!(my_wave_predecessor_touched_down(L1, &o));
        assert!(!my_wave_predecessor_touched_down(R1, &o), "R1 follows R2");
        let still_swinging = seen(&[(L2, LegPhase::TouchDown)], &[(L2, LegPhase::Swing)]);
        assert!(!my_wave_predecessor_touched_down(L1, &still_swinging));
    }

    #[test]
    fn a_foremost_leg_sees_its_diagonal_begin_to_swing_through_the_leg_between() {
        // L3 lifts off: L2 is held. R1, two steps from L2, sees the diagonal's swing begin.
        let mut o = Observations::none();
        o.latest[L2.index()] = Some(held(L2));
        o.held_for[L2.index()] = Some(0.02);
        assert!(other_half_began_to_swing(R1, &o, 0.1));
        o.held_for[L2.index()] = Some(0.3);
        assert!(!other_half_began_to_swing(R1, &o, 0.1), "too long ago");
    }

    #[test]
    fn a_leg_comes_back_with_a_new_incarnation_or_a_state_after_none() {
        let mut o = Observations::none();
        o.latest[L2.index()] = Some(LegState { incarnation: 2, ..state(L2, LegPhase::Stance) });
        let mut before = [None; 6];
        assert!(a_leg_came_back(&o, &before), "a state where there was none");
        before[L2.index()] = Some(1);
        assert!(a_leg_came_back(&o, &before), "another incarnation");
        before[L2.index()] = Some(2);
        assert!(!a_leg_came_back(&o, &before), "the same incarnation goes on");
        o.latest[L2.index()] = None;
        assert!(!a_leg_came_back(&o, &before), "going down is no coming back");
    }

    #[test]
    fn news_of_a_disturbance_spreads_and_a_new_one_is_numbered_past_it() {
        let mut o = Observations::none();
        o.latest[L2.index()] = Some(LegState { disturbance: 4, ..state(L2, LegPhase::Stance) });
        o.latest[R1.index()] = Some(LegState { disturbance: 2, ..state(R1, LegPhase::Stance) });
        assert_eq!(latest_disturbance(2, &o, false), 4, "heard of from L2");
        assert_eq!(latest_disturbance(5, &o, false), 5, "I knew of a later one");
        assert_eq!(latest_disturbance(2, &o, true), 5, "seen myself: past every one heard of");
    }

    #[test]
    fn a_reversal_a_turn_or_another_gaits_speed_is_a_new_walk_and_a_curve_is_not() {
        let ahead = Walk { axis: nalgebra::Vector3::x(), travel: Travel::Forward, swing_slots: 2.0 };
        assert!(a_new_walk(ahead, Walk { axis: -nalgebra::Vector3::x(), travel: Travel::Backward, ..ahead }));
        assert!(a_new_walk(ahead, Walk { axis: -nalgebra::Vector3::y(), ..ahead }), "sideways now");
        let a_little_right = nalgebra::Vector3::new(30_f64.to_radians().cos(), -30_f64.to_radians().sin(), 0.0);
        assert!(!a_new_walk(ahead, Walk { axis: a_little_right, ..ahead }), "30 deg is a curve");
        assert!(a_new_walk(ahead, Walk { swing_slots: 3.0, ..ahead }), "half the speed: a tetrapod's walk");
        assert!(!a_new_walk(ahead, Walk { swing_slots: 2.25, ..ahead }), "a fifth slower: still a tripod's");
        assert!(!a_new_walk(ahead, ahead));
    }

    #[test]
    fn a_riser_stops_a_foot_from_the_front_and_a_floor_does_not() {
        let forward = nalgebra::Vector3::x();
        assert!(stopped_from_the_front(&[-8.0, 0.5, 3.0], &forward), "pushed back more than up: a riser");
        assert!(!stopped_from_the_front(&[-2.0, 0.0, 10.0], &forward), "held up, some friction: a floor");
        assert!(!stopped_from_the_front(&[5.0, 0.0, 1.0], &forward), "pushed forwards: not an obstacle ahead");
    }

    #[test]
    fn a_stance_makes_up_the_ground_a_deep_slowdown_cost_it_and_nothing_else() {
        let dt = 0.005;
        let shallow = (0..20).fold(SlowdownLoss::default(), |loss, _| loss.after_tick(0.9, 0.15, dt));
        assert!((shallow.lost - 20.0 * 0.1 * 0.15 * dt).abs() < 1e-12, "the ground lost is counted");
        assert_eq!(shallow.made_up(), 0.0, "but a shallow slowdown is not made up");
        let deep = shallow.after_tick(0.2, 0.15, dt);
        assert!((deep.made_up() - (shallow.lost + 0.8 * 0.15 * dt)).abs() < 1e-12, "a deep one makes up all of it");
        assert_eq!(deep.after_tick(1.0, 0.15, dt).made_up(), deep.made_up(), "full speed loses nothing");
        assert_eq!(deep.forgo().after_tick(0.2, 0.15, dt).made_up(), 0.0, "a stance that saw a fault makes up nothing");
    }

    #[test]
    fn every_rule_is_known_by_its_name_and_numbered_in_order() {
        for (i, rule) in Rule::ALL.into_iter().enumerate() {
            assert_eq!(rule.number(), i + 1);
            assert_eq!(rule.name().parse::<Rule>(), Ok(rule));
            assert!(!rule.summary().is_empty());
            assert!(RuleSwitches::ALL_ON.is_on(rule) && !RuleSwitches::ALL_ON.without(rule).is_on(rule));
            assert_eq!(RuleSwitches::ALL_ON.without(rule).with(rule, true), RuleSwitches::ALL_ON);
        }
    }

    #[test]
    fn rules_are_switched_off_by_name() {
        let switches = RuleSwitches::all_on_except("search-inhibition, load-seeking").unwrap();
        assert!(!switches.is_on(Rule::SearchInhibition) && !switches.is_on(Rule::LoadSeeking) && switches.is_on(Rule::Inhibition));
        assert_eq!(switches.disabled(), "search-inhibition,load-seeking");
        assert_eq!(RuleSwitches::all_on_except("").unwrap(), RuleSwitches::ALL_ON);
        assert!(RuleSwitches::all_on_except("rule-9").unwrap_err().to_string().contains("allowed are inhibition"));
    }

    #[test]
    fn a_dead_leg_is_skipped_as_a_promotion_target() {
        // L3 lifts off; its first target L2 is dead: the promotion goes to R2.
        let o = seen(&[(L3, LegPhase::LiftOff), (R2, LegPhase::Stance)], &[(L3, LegPhase::Stance)]);
        assert_eq!(promotion(R2, &o, RuleSwitches::ALL_ON, 0.03, 0.02), 0.03);
    }

    #[test]
    fn rule_2_promotes_the_first_target_in_stance() {
        // L3 lifts off; L2 (first choice) is in stance: L2 is promoted, R2 is not.
        let o = seen(&[(L3, LegPhase::LiftOff), (L2, LegPhase::Stance), (R2, LegPhase::Stance)], &[(L3, LegPhase::Stance)]);
        assert_eq!(promotion(L2, &o, RuleSwitches::ALL_ON, 0.03, 0.02), 0.03);
        assert_eq!(promotion(R2, &o, RuleSwitches::ALL_ON, 0.03, 0.02), 0.0);
        // L2 swinging: the promotion passes to R2.
        let o = seen(&[(L3, LegPhase::LiftOff), (L2, LegPhase::Swing), (R2, LegPhase::Stance)], &[(L3, LegPhase::Stance)]);
        assert_eq!(promotion(R2, &o, RuleSwitches::ALL_ON, 0.03, 0.02), 0.03);
        // Only the transition counts, not the ongoing swing.
        let o = seen(&[(L3, LegPhase::Swing), (L2, LegPhase::Stance)], &[(L3, LegPhase::Swing)]);
        assert_eq!(promotion(L2, &o, RuleSwitches::ALL_ON, 0.03, 0.02), 0.0);
    }

    #[test]
    fn rule_3_fires_on_touch_down() {
        let o = seen(&[(R2, LegPhase::Stance), (R1, LegPhase::Stance)], &[(R2, LegPhase::TouchDown)]);
        assert_eq!(promotion(R1, &o, RuleSwitches::ALL_ON, 0.03, 0.02), 0.02);
        let off = RuleSwitches::ALL_ON.without(Rule::TouchDownPromotion);
        assert_eq!(promotion(R1, &o, off, 0.03, 0.02), 0.0);
    }

    fn standing(leg: LegId, x: f64, y: f64) -> LegState {
        LegState { foot: [x, y, -0.14], ..state(leg, LegPhase::Stance) }
    }

    #[test]
    fn stability_guard_measures_the_edge_left_behind() {
        let mut o = Observations::none();
        // R1 lifting: the front edge becomes L1-R2.
        o.latest[L1.index()] = Some(standing(L1, 0.14, 0.32));
        o.latest[R2.index()] = Some(standing(R2, -0.1, -0.32));
        let margin = support_margin_without(R1, [0.3, -0.32, -0.14], &o).unwrap();
        // The line through (0.14, 0.32) and (-0.1, -0.32) crosses y = 0 at x = 0.02.
        assert!(margin > 0.0 && margin < 0.02, "{margin}");
        // Both far back: the centre of mass would be in front of the edge.
        o.latest[L1.index()] = Some(standing(L1, 0.0, 0.32));
        assert!(support_margin_without(R1, [0.3, -0.32, -0.14], &o).unwrap() < 0.0);
        // A middle leg's edge is the ipsilateral line, far from the centre.
        o.latest[R1.index()] = Some(standing(R1, 0.2, -0.32));
        o.latest[R3.index()] = Some(standing(R3, -0.2, -0.32));
        let middle = support_margin_without(R2, [0.0, -0.3205, -0.14], &o).unwrap();
        assert!((middle - 0.32).abs() < 1e-9, "{middle}");
        // Turning: a middle foot inside its neighbours' line holds up nothing they do not.
        let inside = support_margin_without(R2, [0.1, -0.28, -0.14], &o).unwrap();
        assert!((inside - 0.32).abs() < 1e-9, "{inside}");
        // A swinging neighbour: unknown.
        o.latest[R3.index()] = Some(state(R3, LegPhase::Swing));
        assert_eq!(support_margin_without(R2, [0.0, -0.32, -0.14], &o), None);
    }

    #[test]
    fn handshake_gives_way_to_the_more_urgent_neighbour() {
        let mut mine = state(L2, LegPhase::Stance);
        mine.swing_request = true;
        mine.progress = 1.01;
        let mut o = Observations::none();
        let mut other = state(L3, LegPhase::Stance);
        other.swing_request = true;
        other.progress = 1.02;
        o.latest[L3.index()] = Some(other);
        assert!(must_yield(L2, &mine, &o));
        // Equal progress: the rear leg goes first; the two always agree.
        other.progress = 1.01;
        o.latest[L3.index()] = Some(other);
        assert!(must_yield(L2, &mine, &o));
        let mut o3 = Observations::none();
        o3.latest[L2.index()] = Some(mine);
        assert!(!must_yield(L3, &other, &o3));
    }
}
