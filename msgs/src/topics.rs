//! The one topic table of the system: every topic's name, message type and QoS, typed so that a
//! publisher and its subscribers cannot disagree.

use crate::foxglove_msgs::Grid;
use crate::geographic_msgs::GeoPoseStamped;
use crate::geometry_msgs::PoseStamped;
use crate::grid_map_msgs::GridMap;
use crate::message::{RosMessage, TypeInfo};
use crate::msg::{MapInfo, MapMetrics, MissionStatus, Observation};
use crate::nav_msgs::{Odometry, Path};
use crate::rcl_interfaces::{Log, ParameterEvent};
use crate::rosgraph_msgs::Clock;
use crate::sensor_msgs::NavSatFix;
use crate::tf2_msgs::TFMessage;
use std::marker::PhantomData;

/// DDS reliability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    /// Lost samples are resent (observations, waypoints, status).
    Reliable,
    /// Newest wins, nothing is resent.
    BestEffort,
}

/// DDS durability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    /// Only subscribers present at publication time get a sample.
    Volatile,
    /// The publisher keeps its last `depth` samples for subscribers that join later.
    TransientLocal,
}

/// QoS profile of a topic, in the terms of `ros2 topic info --verbose`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    pub reliability: Reliability,
    pub durability: Durability,
    /// History depth (KEEP_LAST).
    pub depth: u32,
}

impl Qos {
    /// Reliable, volatile, keep last `depth`: a stream where every sample matters.
    pub const fn reliable(depth: u32) -> Self {
        Qos {
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
            depth,
        }
    }

    /// Reliable and transient-local with depth 1: the latest state, delivered to late joiners.
    pub const fn latched() -> Self {
        Qos::latched_depth(1)
    }

    /// Reliable, transient local, keeping the last `depth` samples for late joiners.
    pub const fn latched_depth(depth: u32) -> Self {
        Qos {
            reliability: Reliability::Reliable,
            durability: Durability::TransientLocal,
            depth,
        }
    }
}

/// A topic of message type `M`. `name` is relative: the runtime puts it under the namespace
/// (default `/asv`), except absolute names such as `/clock`.
#[derive(Debug)]
pub struct Topic<M> {
    pub name: &'static str,
    pub qos: Qos,
    _message: PhantomData<fn() -> M>,
}

impl<M> Clone for Topic<M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for Topic<M> {}

impl<M: RosMessage> Topic<M> {
    const fn new(name: &'static str, qos: Qos) -> Self {
        Topic {
            name,
            qos,
            _message: PhantomData,
        }
    }

    /// The untyped row of this topic in [`all`].
    pub fn info(&self) -> TopicInfo {
        TopicInfo {
            name: self.name,
            message: M::INFO,
            qos: self.qos,
        }
    }
}

/// One row of the topic table with the message type erased (for recorders and introspection).
#[derive(Debug, Clone, Copy)]
pub struct TopicInfo {
    pub name: &'static str,
    pub message: &'static TypeInfo,
    pub qos: Qos,
}

/// Sim time, published by `sensor_sim` (absolute name, as ROS 2 expects it).
pub const CLOCK: Topic<Clock> = Topic::new("/clock", Qos::reliable(1));
/// Every sensor reading, one per cell crossed, in sequence order (`sensor_sim` -> `field_estimator`).
pub const OBSERVATIONS: Topic<Observation> = Topic::new("observations", Qos::reliable(1000));
/// What `sensor_sim`'s observations writer offers: [`OBSERVATIONS`]'s reliable stream, the last
/// 500 readings kept for readers that join later: a restarted estimator asking transient local
/// takes the older ones back from its own `state_file`, so these need only cover the seconds it
/// was down (500 is a minute of readings at the default time scale, ~8 a wall second). Bounded,
/// so that the writer's cache (~1.8 kB a reading in rustdds) stays flat on a long mission. A
/// volatile reader matches it as it matches any writer of the topic.
pub const OBSERVATIONS_KEPT: Qos = Qos::latched_depth(500);
/// What a restarted estimator asks of [`OBSERVATIONS`]: transient local (the readings kept from
/// before it matched), with the stream's own depth of unread samples (1,000), not the writer's.
pub const OBSERVATIONS_ASKED: Qos = Qos::latched_depth(OBSERVATIONS.qos.depth);
/// The scenario's true field, published once (`sensor_sim`; layer `ground_truth`).
pub const GROUND_TRUTH: Topic<GridMap> = Topic::new("ground_truth", Qos::latched());
/// Where the vessel may go, published once (`sensor_sim` -> `planner`; layer `water`: 1 for
/// water, 0 for land, which no planned move enters or crosses).
pub const NAVIGATION_MAP: Topic<GridMap> = Topic::new("navigation_map", Qos::latched());
/// The latest estimate: layers `mean`, `epistemic`, `aleatoric` (`field_estimator` -> `planner`).
pub const MAP: Topic<GridMap> = Topic::new("map", Qos::latched());
/// The latest estimate as Foxglove draws it (fields `mean`, `epistemic`, `aleatoric`,
/// `observations`; `field_estimator`), beside [`MAP`] for grid_map users.
pub const MAP_GRID: Topic<Grid> = Topic::new("map_grid", Qos::latched());
/// The true field as Foxglove draws it (field `ground_truth`; `sensor_sim`).
pub const GROUND_TRUTH_GRID: Topic<Grid> = Topic::new("ground_truth_grid", Qos::latched());
/// What went into the latest map: observation count, model, model time (`field_estimator`).
pub const MAP_INFO: Topic<MapInfo> = Topic::new("map_info", Qos::latched());
/// How each map scores against the ground truth, once there is one (`field_estimator`; a
/// simulation's: for plots such as Foxglove's).
pub const MAP_METRICS: Topic<MapMetrics> = Topic::new("map_metrics", Qos::reliable(100));
/// The vessel's pose and velocity (`waypoint_follower` -> `sensor_sim`, `planner`).
pub const ODOMETRY: Topic<Odometry> = Topic::new("odom", Qos::reliable(10));
/// The next cell to go to (`planner` -> `waypoint_follower`).
pub const WAYPOINT: Topic<PoseStamped> = Topic::new("waypoint", Qos::reliable(10));
/// The same waypoint as a latitude and longitude (`planner`; for an autopilot bridge).
pub const WAYPOINT_GEO: Topic<GeoPoseStamped> = Topic::new("waypoint_geo", Qos::reliable(10));
/// The vessel's satellite fix, with every odometry (`waypoint_follower`; a vessel's GNSS driver).
pub const FIX: Topic<NavSatFix> = Topic::new("fix", Qos::reliable(10));
/// The planner's whole candidate trajectory, of which only the first step is executed.
pub const PLAN: Topic<Path> = Topic::new("plan", Qos::reliable(10));
/// The path the vessel has travelled, from its odometry: a point every half cell, the last 1,000
/// (`planner`, with each decision; latched, for a view that joins late).
pub const TRACK: Topic<Path> = Topic::new("track", Qos::latched());
/// Mission progress after each decision (`planner`).
pub const STATUS: Topic<MissionStatus> = Topic::new("status", Qos::reliable(100));
/// The waypoint just reached (`waypoint_follower` -> `planner`).
pub const ARRIVAL: Topic<PoseStamped> = Topic::new("arrival", Qos::reliable(10));

/// The moving transform odom -> base_link at each odometry (`waypoint_follower`; absolute name,
/// where tf2, RViz and Foxglove look).
pub const TF: Topic<TFMessage> = Topic::new("/tf", Qos::reliable(100));
/// The fixed transform map -> odom, published once (`waypoint_follower`).
pub const TF_STATIC: Topic<TFMessage> = Topic::new("/tf_static", Qos::latched());

/// Every node's log records at info and above (absolute name, as ROS 2 expects it; late joiners
/// such as a recorder started after a node get the last 1000).
pub const ROSOUT: Topic<Log> = Topic::new("/rosout", Qos::latched_depth(1000));

/// Parameter declarations and changes of every node (published by the ROS 2 client library;
/// recorded, so a bag shows each live change).
pub const PARAMETER_EVENTS: Topic<ParameterEvent> =
    Topic::new("/parameter_events", Qos::reliable(1000));

/// Every topic of the system.
pub fn all() -> [TopicInfo; 21] {
    [
        CLOCK.info(),
        OBSERVATIONS.info(),
        GROUND_TRUTH.info(),
        NAVIGATION_MAP.info(),
        MAP.info(),
        MAP_GRID.info(),
        GROUND_TRUTH_GRID.info(),
        MAP_INFO.info(),
        MAP_METRICS.info(),
        ODOMETRY.info(),
        WAYPOINT.info(),
        WAYPOINT_GEO.info(),
        FIX.info(),
        PLAN.info(),
        TRACK.info(),
        STATUS.info(),
        ARRIVAL.info(),
        TF.info(),
        TF_STATIC.info(),
        ROSOUT.info(),
        PARAMETER_EVENTS.info(),
    ]
}

/// Something done with each topic of the table at its message type (subscribe it, record it,
/// echo it): the typed way to walk [`all`].
pub trait TopicVisitor {
    fn visit<M: RosMessage>(&mut self, topic: Topic<M>);
}

/// Calls `v` on every topic of the table, in the order of [`all`].
pub fn visit_all(v: &mut impl TopicVisitor) {
    v.visit(CLOCK);
    v.visit(OBSERVATIONS);
    v.visit(GROUND_TRUTH);
    v.visit(NAVIGATION_MAP);
    v.visit(MAP);
    v.visit(MAP_GRID);
    v.visit(GROUND_TRUTH_GRID);
    v.visit(MAP_INFO);
    v.visit(MAP_METRICS);
    v.visit(ODOMETRY);
    v.visit(WAYPOINT);
    v.visit(WAYPOINT_GEO);
    v.visit(FIX);
    v.visit(PLAN);
    v.visit(TRACK);
    v.visit(STATUS);
    v.visit(ARRIVAL);
    v.visit(TF);
    v.visit(TF_STATIC);
    v.visit(ROSOUT);
    v.visit(PARAMETER_EVENTS);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_ros_valid() {
        let topics = all();
        for (i, t) in topics.iter().enumerate() {
            assert!(
                topics[i + 1..].iter().all(|o| o.name != t.name),
                "{}",
                t.name
            );
            let bare = t.name.trim_start_matches('/');
            assert!(!bare.is_empty() && !bare.starts_with(|c: char| c.is_ascii_digit()));
            assert!(
                bare.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/'),
                "{}",
                t.name
            );
        }
    }

    #[test]
    fn the_visitor_walks_the_whole_table() {
        struct Names(Vec<&'static str>);
        impl TopicVisitor for Names {
            fn visit<M: RosMessage>(&mut self, topic: Topic<M>) {
                self.0.push(topic.name);
            }
        }
        let mut n = Names(Vec::new());
        visit_all(&mut n);
        assert_eq!(n.0, all().map(|t| t.name).to_vec());
    }

    #[test]
    fn late_joiners_get_the_ground_truth_and_the_latest_map() {
        assert_eq!(GROUND_TRUTH.qos.durability, Durability::TransientLocal);
        assert_eq!(MAP.qos.durability, Durability::TransientLocal);
        assert_eq!(MAP_GRID.qos.durability, Durability::TransientLocal);
        assert_eq!(GROUND_TRUTH_GRID.qos.durability, Durability::TransientLocal);
        assert_eq!(OBSERVATIONS.qos.reliability, Reliability::Reliable);
    }
}
