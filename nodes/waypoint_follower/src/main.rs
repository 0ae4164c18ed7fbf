//! The `waypoint_follower` node executable: one OS process per node, named after it.
fn main() -> std::process::ExitCode {
    asv_runtime::node_main::<waypoint_follower::WaypointFollowerParams>()
}
