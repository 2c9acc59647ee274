//! Everything Rerun: entity paths, styling, the five-tab blueprint, and the sink that streams
//! each step to live viewers and `.rrd` files.

pub mod blueprint;
pub mod check;
pub mod columns;
pub mod compare;
pub mod diagnostics;
pub mod experiment_doc;
pub mod frame;
pub mod frames3d;
pub mod labels;
pub mod lesson_server;
pub mod live;
pub mod outputs;
pub mod paths;
pub mod reference;
pub mod scenery;
pub mod sink;
pub mod style;
pub mod uncertainty;
