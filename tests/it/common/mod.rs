//! Helpers shared by the integration-test modules (`crate::common::…`): where the assets
//! are and how to run the binary ([`assets`]), small glTF files built in code
//! ([`fixtures`]), and the Khronos validator ([`validator`]).

pub mod assets;
pub mod fixtures;
pub mod validator;
