//! (in progress)
/// eq. 8
pub fn sigma(triangle_count: usize) -> u32 { 1 + (triangle_count / 10_000) as u32 }
