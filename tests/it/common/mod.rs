//! Helpers shared by the integration-test modules (`crate::common::…`): where the assets
//! are and how to run the binary ([`assets`]), small glTF files built in code
//! ([`fixtures`]), the Khronos validator ([`validator`]), three-vrm ([`three_vrm`]) and a
//! running `morphmix serve` ([`serve`]).

pub mod assets;
pub mod fixtures;
pub mod serve;
pub mod three_vrm;
pub mod validator;
