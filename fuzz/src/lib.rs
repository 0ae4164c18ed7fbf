//! What the fuzz targets run: each node's decode of its DDS inputs ([`node_inputs`]).
pub mod node_inputs;
