//! The end-to-end tests of `scraper-sim` and its companions, as one test binary: each file of
//! tests/ beside this one is a module, and the `*_support` modules are shared by them.
//!
//! One binary, not one per file: each test crate compiled its own copy of the support code and
//! of iceoryx2's generic services, and linked them, so the 37 binaries took 450 s of a clean
//! build against this one's 123 s (docs/performance.md). One harness also runs tests of
//! different files side by side, where cargo ran the binaries one after another. Pick tests by
//! module path, e.g. `cargo test --release --workspace --test e2e tunnel_tls::` (`--workspace`
//! keeps scripts/test.sh's build: a package built alone gets other cargo features).

// The support code, shared by the modules below.
mod cli_support;
mod controller_support;
mod gateway_support;
mod node_support;
mod soak_support;
mod tunnel_support;
// The node's loop-thread allocation counter (a global allocator that counts only on a thread
// the node under test arms, so the other tests' allocations are not counted).
#[path = "../bus/tests/common/loop_alloc.rs"]
mod loop_alloc;

mod batch_cli;
mod batch_shard;
mod benchmark_cli;
mod clients_pubsub;
mod controller_python;
mod controller_rust;
mod gateway_fault_targets;
mod gateway_foxglove;
mod gateway_hardening;
mod gateway_modbus;
mod gateway_opcua;
mod hardening_config;
mod hardening_peers;
mod hardening_permissions;
mod hardening_recording;
mod hmi_cli;
mod hmi_expiry;
mod hmi_monitor_tmux;
mod hmi_pubsub;
mod hmi_record;
mod mcap_export;
mod node_bus;
mod node_lifecycle;
mod node_record;
mod node_snapshot;
mod node_timemodes;
mod plot_cli;
mod replay_cli;
mod soak_attach;
mod soak_detector;
mod soak_progress;
mod tunnel_link;
mod tunnel_pubsub;
mod tunnel_remote;
mod tunnel_tls;
