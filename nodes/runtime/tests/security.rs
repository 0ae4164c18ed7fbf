//! DDS Security's access control as the keystore grants it: a participant of the follower's
//! enclave may publish the odometry, not a waypoint; without the enclave's files Enforce refuses
//! to start and Permissive starts without security.
#![allow(clippy::unwrap_used)]

use asv_msgs::topics;
use asv_runtime::{Pub, dds, security};

#[test]
fn an_enclave_publishes_what_its_permissions_grant_and_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    let ks = dir.path().join("keystore");
    security::create_keystore(&ks).unwrap();
    security::create_enclave(&ks, "/asv/waypoint_follower").unwrap();
    let settings = |enclave: &str, strategy: &str| {
        security::Settings::from_vars(Some("true"), Some(strategy), ks.to_str(), None, enclave)
            .unwrap()
            .unwrap()
    };
    let join =
        |s: &security::Settings| dds::secured_context(145, dds::DiscoveryRange::Localhost, Some(s));
    let runtime = asv_runtime::client::runtime().unwrap();
    runtime.block_on(async {
        let context = join(&settings("/asv/waypoint_follower", "Enforce")).unwrap();
        let mut node = asv_runtime::client::node(&context, "/asv", "waypoint_follower").unwrap();
        assert!(Pub::new(&mut node, "/asv", topics::ODOMETRY).is_ok());
        let err = Pub::new(&mut node, "/asv", topics::WAYPOINT)
            .err()
            .expect("the follower's enclave published a waypoint");
        assert!(err.to_string().contains("/asv/waypoint"), "{err}");
        // No enclave of that name: Enforce does not start, Permissive starts unsecured.
        let err = join(&settings("/asv/planner", "Enforce"))
            .err()
            .unwrap()
            .to_string();
        assert!(
            err.contains("enclave `/asv/planner`") && err.contains("cert.pem"),
            "{err}"
        );
        assert!(join(&settings("/asv/planner", "Permissive")).is_ok());
    });
}
