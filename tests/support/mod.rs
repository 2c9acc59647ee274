pub mod rrd;
