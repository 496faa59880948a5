//! Helpers shared by the integration tests (`mod common;` in each test crate).

pub mod assets;
pub mod fixtures;
pub mod validator;
