use super::*;
use crate::config::{DesignPoint, Storage};

fn plan(f: impl FnOnce(&mut DesignPoint)) -> Plan {
    let mut dp = DesignPoint::paper();
    f(&mut dp);
    dp.validate().unwrap();
    Plan::new(&dp)
}

fn both(p: &Plan) -> (SimResult, SimResult) {
    let e = simulate(p, Mode::Exact, true).unwrap();
    let f = simulate(p, Mode::Fast, true).unwrap();
    (e, f)
}

#[test]
fn debug_paper() {
    let p = plan(|_| {});
    let (e, f) = both(&p);
    println!("{:#?}", f.summary);
    println!("exact {:#?}", e.summary);
    println!("{:?}", &f.passes[..3]);
}
