//! What the sim's test files share.

/// Each check as a test in each engine: `bullet::name` and `mujoco::name`.
#[macro_export]
macro_rules! in_both_engines {
    ($($name:ident),* $(,)?) => {
        mod bullet {
            $(#[test] fn $name() { super::$name(bound_sim::Engine::Bullet) })*
        }
        mod mujoco {
            $(#[test] fn $name() { super::$name(bound_sim::Engine::Mujoco) })*
        }
    };
}
