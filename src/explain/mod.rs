//! Explaining each disagreement: which fault explains the ratio map ([`models`]) and whether
//! the stated input uncertainties alone explain the ratio ([`budget`]).
//!
//! Both are pure maths on arrays; the harness gathers their inputs per frame.

pub mod models;
pub mod budget;
