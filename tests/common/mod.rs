//! Helpers shared by the integration tests.

pub use jam::criteria::testing::quiet_row;
