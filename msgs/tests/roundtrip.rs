//! Property: every message type survives CDR encode -> decode unchanged, and every truncation of
//! its encoding is an error, never a panic.
#![allow(clippy::unwrap_used)]

use asv_msgs::RosMessage;
use asv_msgs::builtin_interfaces::Time;
use asv_msgs::foxglove_msgs::{Grid, PackedElementField, Vector2};
use asv_msgs::geographic_msgs::{GeoPoint, GeoPose, GeoPoseStamped};
use asv_msgs::geometry_msgs::*;
use asv_msgs::grid_map_msgs::{GridMap, GridMapInfo};
use asv_msgs::msg::{MissionStatus, Observation};
use asv_msgs::nav_msgs::{Odometry, Path};
use asv_msgs::rosgraph_msgs::Clock;
use asv_msgs::sensor_msgs::{NavSatFix, NavSatStatus};
use asv_msgs::std_msgs::*;
use asv_msgs::tf2_msgs::TFMessage;
use proptest::collection::vec;
use proptest::num::{f32 as pf32, f64 as pf64};
use proptest::prelude::*;
use std::fmt::Debug;

fn f64s() -> impl Strategy<Value = f64> {
    pf64::NORMAL | pf64::SUBNORMAL | pf64::ZERO | pf64::INFINITE
}
fn f32s() -> impl Strategy<Value = f32> {
    pf32::NORMAL | pf32::SUBNORMAL | pf32::ZERO | pf32::INFINITE
}
fn text() -> impl Strategy<Value = String> {
    "\\PC{0,9}"
}

prop_compose! {
    fn time()(sec in any::<i32>(), nanosec in any::<u32>()) -> Time { Time { sec, nanosec } }
}
prop_compose! {
    fn header()(stamp in time(), frame_id in text()) -> Header { Header { stamp, frame_id } }
}
prop_compose! {
    fn point()(x in f64s(), y in f64s(), z in f64s()) -> Point { Point { x, y, z } }
}
prop_compose! {
    fn vector3()(x in f64s(), y in f64s(), z in f64s()) -> Vector3 { Vector3 { x, y, z } }
}
prop_compose! {
    fn quaternion()(x in f64s(), y in f64s(), z in f64s(), w in f64s()) -> Quaternion {
        Quaternion { x, y, z, w }
    }
}
prop_compose! {
    fn pose()(position in point(), orientation in quaternion()) -> Pose { Pose { position, orientation } }
}
prop_compose! {
    fn covariance()(v in vec(f64s(), 36)) -> Covariance {
        let mut c = [0.0; 36];
        c.copy_from_slice(&v);
        Covariance(c)
    }
}
prop_compose! {
    fn pose_stamped()(header in header(), pose in pose()) -> PoseStamped { PoseStamped { header, pose } }
}
prop_compose! {
    fn pose_cov()(pose in pose(), covariance in covariance()) -> PoseWithCovariance {
        PoseWithCovariance { pose, covariance }
    }
}
prop_compose! {
    fn twist()(linear in vector3(), angular in vector3()) -> Twist { Twist { linear, angular } }
}
prop_compose! {
    fn twist_cov()(twist in twist(), covariance in covariance()) -> TwistWithCovariance {
        TwistWithCovariance { twist, covariance }
    }
}
prop_compose! {
    fn dimension()(label in text(), size in any::<u32>(), stride in any::<u32>()) -> MultiArrayDimension {
        MultiArrayDimension { label, size, stride }
    }
}
prop_compose! {
    fn layout()(dim in vec(dimension(), 0..3), data_offset in any::<u32>()) -> MultiArrayLayout {
        MultiArrayLayout { dim, data_offset }
    }
}
prop_compose! {
    fn multi_array()(layout in layout(), data in vec(f32s(), 0..40)) -> Float32MultiArray {
        Float32MultiArray { layout, data }
    }
}
prop_compose! {
    fn grid_info()(resolution in f64s(), length_x in f64s(), length_y in f64s(), pose in pose()) -> GridMapInfo {
        GridMapInfo { resolution, length_x, length_y, pose }
    }
}
prop_compose! {
    fn grid_map()(
        header in header(), info in grid_info(), layers in vec(text(), 0..4),
        basic_layers in vec(text(), 0..2), data in vec(multi_array(), 0..3),
        outer_start_index in any::<u16>(), inner_start_index in any::<u16>(),
    ) -> GridMap {
        GridMap { header, info, layers, basic_layers, data, outer_start_index, inner_start_index }
    }
}
prop_compose! {
    fn transform()(translation in vector3(), rotation in quaternion()) -> Transform {
        Transform { translation, rotation }
    }
}
prop_compose! {
    fn transform_stamped()(header in header(), child_frame_id in text(), transform in transform()) -> TransformStamped {
        TransformStamped { header, child_frame_id, transform }
    }
}
prop_compose! {
    fn tf()(transforms in vec(transform_stamped(), 0..4)) -> TFMessage { TFMessage { transforms } }
}
prop_compose! {
    fn fix()(
        header in header(), status in any::<i8>(), service in any::<u16>(), latitude in f64s(),
        longitude in f64s(), altitude in f64s(), cov in vec(f64s(), 9), kind in any::<u8>(),
    ) -> NavSatFix {
        NavSatFix {
            header, status: NavSatStatus { status, service }, latitude, longitude, altitude,
            position_covariance: cov.try_into().unwrap(), position_covariance_type: kind,
        }
    }
}
prop_compose! {
    fn geo_pose()(
        header in header(), latitude in f64s(), longitude in f64s(), altitude in f64s(),
        orientation in quaternion(),
    ) -> GeoPoseStamped {
        GeoPoseStamped {
            header,
            pose: GeoPose { position: GeoPoint { latitude, longitude, altitude }, orientation },
        }
    }
}
prop_compose! {
    fn vector2()(x in f64s(), y in f64s()) -> Vector2 { Vector2 { x, y } }
}
prop_compose! {
    fn field()(name in text(), offset in any::<u32>(), kind in any::<u8>()) -> PackedElementField {
        PackedElementField { name, offset, kind }
    }
}
prop_compose! {
    fn grid()(
        timestamp in time(), frame_id in text(), pose in pose(), column_count in any::<u32>(),
        cell_size in vector2(), row_stride in any::<u32>(), cell_stride in any::<u32>(),
        fields in vec(field(), 0..4), data in vec(any::<u8>(), 0..64),
    ) -> Grid {
        Grid { timestamp, frame_id, pose, column_count, cell_size, row_stride, cell_stride, fields, data }
    }
}
prop_compose! {
    fn odometry()(header in header(), child_frame_id in text(), pose in pose_cov(), twist in twist_cov()) -> Odometry {
        Odometry { header, child_frame_id, pose, twist }
    }
}
prop_compose! {
    fn path()(header in header(), poses in vec(pose_stamped(), 0..4)) -> Path { Path { header, poses } }
}
prop_compose! {
    fn observation()(header in header(), sequence in any::<u64>(), position in point(), value in f32s(), noise_std in f32s()) -> Observation {
        Observation { header, sequence, position, value, noise_std }
    }
}
prop_compose! {
    fn status()(
        header in header(), step in any::<u32>(), distance_travelled_m in f64s(), budget_left_m in f64s(),
        active_planner in text(), active_model in text(), observation_count in any::<u64>(), finished in any::<bool>(),
    ) -> MissionStatus {
        MissionStatus { header, step, distance_travelled_m, budget_left_m, active_planner, active_model, observation_count, finished }
    }
}

fn check<M: RosMessage + PartialEq + Debug>(m: &M) -> Result<(), TestCaseError> {
    let bytes = m.to_cdr().unwrap();
    prop_assert_eq!(&bytes[..4], &[0u8, 1, 0, 0]);
    let back = M::from_cdr(&bytes).unwrap();
    prop_assert_eq!(&back, m);
    prop_assert_eq!(back.to_cdr().unwrap(), bytes.clone());
    for cut in [0, 3, 4, bytes.len() / 2, bytes.len() - 1] {
        prop_assert!(M::from_cdr(&bytes[..cut]).is_err(), "cut at {}", cut);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test] fn time_rt(m in time()) { check(&m)?; }
    #[test] fn clock_rt(clock in time()) { check(&Clock { clock })?; }
    #[test] fn header_rt(m in header()) { check(&m)?; }
    #[test] fn dimension_rt(m in dimension()) { check(&m)?; }
    #[test] fn layout_rt(m in layout()) { check(&m)?; }
    #[test] fn multi_array_rt(m in multi_array()) { check(&m)?; }
    #[test] fn point_rt(m in point()) { check(&m)?; }
    #[test] fn quaternion_rt(m in quaternion()) { check(&m)?; }
    #[test] fn pose_rt(m in pose()) { check(&m)?; }
    #[test] fn pose_stamped_rt(m in pose_stamped()) { check(&m)?; }
    #[test] fn pose_cov_rt(m in pose_cov()) { check(&m)?; }
    #[test] fn vector3_rt(m in vector3()) { check(&m)?; }
    #[test] fn twist_rt(m in twist()) { check(&m)?; }
    #[test] fn twist_cov_rt(m in twist_cov()) { check(&m)?; }
    #[test] fn path_rt(m in path()) { check(&m)?; }
    #[test] fn odometry_rt(m in odometry()) { check(&m)?; }
    #[test] fn grid_info_rt(m in grid_info()) { check(&m)?; }
    #[test] fn grid_map_rt(m in grid_map()) { check(&m)?; }
    #[test] fn transform_rt(m in transform()) { check(&m)?; }
    #[test] fn transform_stamped_rt(m in transform_stamped()) { check(&m)?; }
    #[test] fn tf_rt(m in tf()) { check(&m)?; }
    #[test] fn fix_rt(m in fix()) { check(&m)?; }
    #[test] fn geo_pose_rt(m in geo_pose()) { check(&m)?; }
    #[test] fn vector2_rt(m in vector2()) { check(&m)?; }
    #[test] fn field_rt(m in field()) { check(&m)?; }
    #[test] fn grid_rt(m in grid()) { check(&m)?; }
    #[test] fn observation_rt(m in observation()) { check(&m)?; }
    #[test] fn status_rt(m in status()) { check(&m)?; }

    /// NaN payloads survive bit for bit (compared as bytes, since NaN != NaN).
    #[test]
    fn nan_bits_survive(bits in any::<u32>()) {
        let m = Observation { value: f32::from_bits(bits), ..Observation::default() };
        let bytes = m.to_cdr().unwrap();
        prop_assert_eq!(Observation::from_cdr(&bytes).unwrap().value.to_bits(), bits);
    }

    /// Arbitrary bytes never panic the decoders.
    #[test]
    fn garbage_never_panics(mut bytes in vec(any::<u8>(), 0..300)) {
        if bytes.len() >= 2 { bytes[0] = 0; bytes[1] = 1; }
        let _ = GridMap::from_cdr(&bytes);
        let _ = Odometry::from_cdr(&bytes);
        let _ = MissionStatus::from_cdr(&bytes);
        let _ = Path::from_cdr(&bytes);
        let _ = Grid::from_cdr(&bytes);
    }
}

#[test]
fn schema_texts_list_each_dependency_once_in_rosbag2_layout() {
    let text = GridMap::INFO.schema_text();
    let sep = "=".repeat(80);
    for dep in [
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "grid_map_msgs/GridMapInfo",
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
        "std_msgs/Float32MultiArray",
        "std_msgs/MultiArrayLayout",
        "std_msgs/MultiArrayDimension",
    ] {
        let entry = format!("{sep}\nMSG: {dep}\n");
        assert_eq!(text.matches(&entry).count(), 1, "{dep}\n{text}");
    }
    assert!(text.starts_with("std_msgs/Header header\n"));
    assert_eq!(
        GridMap::INFO.dds_name(),
        "grid_map_msgs::msg::dds_::GridMap_"
    );
    assert_eq!(Observation::INFO.ros_name(), "asv_msgs/msg/Observation");
}
