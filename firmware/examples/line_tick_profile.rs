//! Profiling aid: runs straight-line ticks of the controller on the host (for
//! callgrind), no output.
use chasles_core::wire::{Command, CostUnit, MotionScale, Tolerance, WirePose};
use chasles_core::Joints;
use chasles_firmware::hal::{ByteLink, TickSource};
use chasles_firmware::{board, model, Identity};
struct NullLink;
impl ByteLink for NullLink {
    fn read(&mut self, _: &mut [u8]) -> usize {
        0
    }
    fn write(&mut self, b: &[u8]) -> usize {
        b.len()
    }
}
struct Clock(core::cell::Cell<u32>);
impl TickSource for Clock {
    fn now(&self) -> u32 {
        let t = self.0.get() + 1;
        self.0.set(t);
        t
    }
    fn step_cost(&self) -> u32 {
        0
    }
}
fn main() {
    let (mut ctl, mut plant) = board::simulated_arm(Identity::new("p", CostUnit::Cycles)).unwrap();
    let clock = Clock(core::cell::Cell::new(0));
    let _ = ctl.handle(Command::SetTelemetry { period_ticks: 0 });
    let _ = ctl.handle(Command::SetWatchdog { timeout_ms: 10_000 });
    ctl.tick(&mut plant, &mut NullLink, &clock);
    let mut g = model::READY;
    for (x, d) in g.iter_mut().zip([0.2f32, 0.15, -0.2, 0.1, 0.2, -0.3]) {
        *x += d;
    }
    let target = model::ur5().unwrap().fk(&Joints::from(g));
    let r = ctl.handle(Command::MoveLine {
        target: WirePose::from_pose(&target),
        tolerance: Tolerance {
            position: 1e-3,
            orientation: 5e-3,
        },
        scale: MotionScale::FULL,
    });
    assert!(r.is_ok());
    for _ in 0..1000 {
        plant.advance();
        ctl.tick(&mut plant, &mut NullLink, &clock);
    }
    std::hint::black_box(ctl.commanded());
}
