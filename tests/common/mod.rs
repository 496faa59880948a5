//! Helpers shared by the integration tests (`mod common;` in each test crate).

pub mod validator;
pub mod assets;
pub mod fixtures;
