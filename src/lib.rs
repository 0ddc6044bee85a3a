//! EPA toolkit: identify, control, co-simulate and diagnose an electro-pneumatic positioning rig.
//!
//! Data flows one way (DESIGN.md §3):
//! recording → [`ident`] → [`model`] → [`control`] → run ([`rig`], [`fmus`], [`cosim`], [`daq`])
//! → recording → [`diagnose`].

pub mod control;
pub mod cosim;
pub mod daq;
pub mod diagnose;
pub mod experiment;
pub mod fmi;
pub mod fmus;
pub mod fsio;
pub mod ident;
pub mod model;
pub mod plot;
pub mod recording;
pub mod rig;
