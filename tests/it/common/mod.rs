//! Helpers shared by the integration-test modules (`crate::common::…`): where the assets
//! are and how to run the binary ([`assets`]), small glTF files built in code
//! ([`fixtures`]), the Khronos validator ([`validator`]) and three-vrm ([`three_vrm`]).

pub mod assets;
pub mod fixtures;
pub mod three_vrm;
pub mod validator;
