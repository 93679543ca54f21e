//! Rule 7 (ours, after the stick insect's), the elevator reflex: a swinging foot pushed back
//! against its swing more than it is held up has met a riser, not the floor: it rises by
//! `rules.elevator_height` (once a swing) and carries on to its AEP.

/// Rule 7: does the ground reaction `force` on a swinging foot (body frame) push it back
/// against its swing `direction` (unit, horizontal) more than it holds it up?
pub fn stopped_from_the_front(force: &[f64; 3], direction: &nalgebra::Vector3<f64>) -> bool {
    let against = -(force[0] * direction.x + force[1] * direction.y);
    against > force[2].max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_riser_stops_a_foot_from_the_front_and_a_floor_does_not() {
        let forward = nalgebra::Vector3::x();
        assert!(stopped_from_the_front(&[-8.0, 0.5, 3.0], &forward), "pushed back more than up: a riser");
        assert!(!stopped_from_the_front(&[-2.0, 0.0, 10.0], &forward), "held up, some friction: a floor");
        assert!(!stopped_from_the_front(&[5.0, 0.0, 1.0], &forward), "pushed forwards: not an obstacle ahead");
    }
}
