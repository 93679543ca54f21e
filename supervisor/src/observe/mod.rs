//! Observing a run: the channels a run shows (`channels`: every tick's messages, the robot's
//! frames and model from `robot_model`, its URDF from `urdf`, the ground from
//! `ground_view`) and their two sinks, the MCAP recording (`record`) and the live Foxglove
//! view (`live`, behind `live_front`).

pub mod channels;
pub mod ground_view;
pub mod live;
pub mod live_front;
pub mod record;
pub mod robot_model;
pub mod urdf;
