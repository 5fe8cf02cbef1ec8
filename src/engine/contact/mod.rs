//! Contacts: the contact law and the store that keeps every pair with its history.

mod lanes;
pub mod linear_spring;
pub mod store;
