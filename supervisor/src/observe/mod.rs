//! Observing a run: the channels a run shows (`channels`: every tick's messages, the robot's
//! frames and model, the ground from `ground_view`) and their two sinks, the MCAP recording
//! (`record`) and the live Foxglove view (`live`).

pub mod channels;
pub mod ground_view;
pub mod live;
pub mod record;
