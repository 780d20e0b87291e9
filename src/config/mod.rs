//! Configuration: `pipeline.toml` deserialised into a raw mirror, merged with a profile and
//! `--set` overrides, then validated once into typed [`Settings`] that the stages receive.
