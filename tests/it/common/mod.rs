//! Helpers shared by the integration-test modules (`crate::common::…`): where the assets
//! are and how to run the binary ([`assets`]), small glTF files built in code
//! ([`fixtures`]), the Khronos validator ([`validator`]), three-vrm ([`three_vrm`]), a
//! running `morphmix serve` ([`serve`]) and the system Chromium ([`browser`]).

pub mod assets;
pub mod browser;
pub mod fixtures;
pub mod serve;
pub mod three_vrm;
pub mod validator;
