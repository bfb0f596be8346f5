//! What the learners train on: gait-cycle (`.gcd`) and CSV time-series readers, the fetch of
//! packaged data, seed 000's data split and baselines, and seed 000's Table 1 as circuits.
//!
//! Data flow: `fetch` (a verified file on disk) → `gcd` (parsed, with spans) → `gait` (the
//! seed's tests) → `baseline` (the errors to beat); `seed000` writes the circuits they feed.

pub mod baseline;
pub mod fetch;
pub mod gait;
pub mod gcd;
pub mod periodic;
pub mod seed000;
pub mod series;
