//! Tip couple M_tip: a natural boundary term `−M_tip θ(L)` of the energy.

use super::{Context, Effect};
use crate::model::fem::LoadState;
use crate::model::scene::Input;

pub struct TipCouple {
    moment: f64,
}

impl TipCouple {
    pub fn new(moment: f64) -> Self {
        Self { moment }
    }
}

impl Effect for TipCouple {
    fn input(&self) -> Input {
        Input::TipMoment
    }

    fn depends_on_shape(&self) -> bool {
        false
    }

    fn add_to(&self, level: f64, _context: &Context, loads: &mut LoadState) {
        loads.tip_moment += level * self.moment;
    }
}
