//! Properties of the terrain, the contact law and the world over random inputs.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]
// Tests read as "the default scenario, with this changed".
#![allow(clippy::field_reassign_with_default)]

mod common;

use common::*;
use proprio_model::{Mat2, Vec2};
use proprio_sim::contact::{touch_force, ContactParams};
use proprio_sim::terrain::TerrainFor;
use proprio_sim::{ObstacleSpec, Scenario, Side, StairsSpec, Terrain, World, WorldSpec};
use proptest::prelude::*;

fn world_spec() -> impl Strategy<Value = WorldSpec> {
    let stairs = (-1.0..1.0f64, 0.02..0.3f64, 0.1..0.5f64, 1u32..6);
    let obstacle = (-1.0..3.0f64, 0.01..0.2f64, 0.01..0.4f64, 0..3u8);
    (proptest::option::of(stairs), proptest::collection::vec(obstacle, 0..4)).prop_map(
        |(stairs, obstacles)| WorldSpec {
            stairs: stairs.map(|(start_x, rise, run, count)| StairsSpec {
                start_x,
                rise,
                run,
                count,
            }),
            obstacles: obstacles
                .into_iter()
                .map(|(x, height, length, side)| ObstacleSpec {
                    x,
                    height,
                    length,
                    side: [Side::Left, Side::Right, Side::Both][usize::from(side)],
                })
                .collect(),
            ..WorldSpec::default()
        },
    )
}

const R: f64 = 0.01;

proptest! {
    #[test]
    fn points_clear_of_the_surface_touch_nothing_and_points_inside_are_pushed_out(
        world in world_spec(),
        who in 0..3usize,
        x in -2.0..4.5f64,
        dz in -0.05..0.05f64,
    ) {
        let who = [TerrainFor::Left, TerrainFor::Right, TerrainFor::Body][who];
        let terrain = Terrain::new(&world, who);
        let above = terrain.max_height_between(x - R, x + R) + R + 1e-9;
        prop_assert!(terrain.touches(Vec2::new(x, above + dz.abs()), R).is_empty());

        let h = terrain.height_at(x);
        let inside = Vec2::new(x, h - 1e-4 - dz.abs());
        let touches = terrain.touches(inside, R);
        prop_assert!(touches.as_slice().iter().any(|t| t.depth > R));
        for t in touches.as_slice() {
            prop_assert!(t.depth > 0.0 && (t.normal.norm() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn contact_force_pushes_and_stays_in_the_friction_cone(
        depth in 1e-6..0.02f64,
        angle in 0.0..std::f64::consts::TAU,
        vx in -3.0..3.0f64,
        vz in -3.0..3.0f64,
        w in 0.0..200.0f64,
        mu in 0.0..2.0f64,
        stretch in -0.01..0.01f64,
        anchored in any::<bool>(),
    ) {
        let touch = proprio_sim::terrain::Touch {
            depth,
            normal: Vec2::new(angle.cos(), angle.sin()),
            kind: proprio_sim::ContactKind::Floor,
        };
        let t = Vec2::new(touch.normal.y, -touch.normal.x);
        let mut anchor = stretch * t;
        let (f, f_n) = touch_force(
            &ContactParams::DEFAULT,
            mu,
            &touch,
            Vec2::zeros(),
            Vec2::new(vx, vz),
            &(Mat2::identity() * w),
            1e-4,
            anchored.then_some(&mut anchor),
        );
        prop_assert!(f_n >= 0.0 && f.x.is_finite() && f.y.is_finite());
        prop_assert!((f.dot(&touch.normal) - f_n).abs() < 1e-9 * (1.0 + f_n));
        prop_assert!(f.dot(&t).abs() <= mu * f_n * (1.0 + 1e-12) + 1e-12);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]

    #[test]
    fn the_world_stays_finite_under_any_bounded_command(
        height in 0.15..0.35f64,
        pitch in -0.3..0.3f64,
        pwm in proptest::array::uniform8(-1.0..1.0f64),
        stairs in any::<bool>(),
    ) {
        let robot = robot();
        let mut scenario = Scenario::default();
        scenario.robot.start_z = height;
        scenario.robot.start_pitch = pitch;
        if stairs {
            scenario.world.stairs = Some(StairsSpec { start_x: 0.25, rise: 0.15, run: 0.26, count: 3 });
        }
        let mut world = World::new(&scenario, &robot).unwrap();
        for _ in 0..300 {
            assert_finite(world.tick(&pwm));
        }
    }
}
