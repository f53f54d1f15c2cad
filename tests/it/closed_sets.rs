//! Every closed set a command line names parses its own names and refuses any other with the
//! whole set in one line (issue 14 item 3).

use std::str::FromStr;

use qfi::link::host::Sending;
use qfi::link::tune::TunableKind;
use qfi::sco::teach::CodingKind;
use qfi::sco::train::{Model, Refine};
use qfi::sim::{IntegratorKind, PlantName};

fn refuses<T: FromStr<Err = E> + std::fmt::Debug, E: std::fmt::Display>(listed: &str) {
    let e = T::from_str("nonesuch").unwrap_err().to_string();
    assert!(e.contains(listed) && e.contains("`nonesuch`") && !e.contains('\n'), "{e}");
}

#[test]
fn each_set_reads_its_names_and_lists_them_when_refusing() {
    assert_eq!("gains".parse::<Sending>().unwrap(), Sending::Gains);
    assert_eq!("force".parse::<Sending>().unwrap(), Sending::Force);
    refuses::<Sending, _>("expected force or gains");
    assert_eq!("qfi-scale".parse::<TunableKind>().unwrap(), TunableKind::QfiScale);
    assert_eq!(TunableKind::Teach.as_str().parse::<TunableKind>().unwrap(), TunableKind::Teach);
    refuses::<TunableKind, _>("expected kb, qfi-scale or teach");
    assert_eq!("state".parse::<CodingKind>().unwrap(), CodingKind::State);
    refuses::<CodingKind, _>("expected time or state");
    assert_eq!("tsukamoto".parse::<Model>().unwrap(), Model::Tsukamoto);
    refuses::<Model, _>("expected sugeno, mamdani or tsukamoto");
    assert_eq!("mutual-information".parse::<Refine>().unwrap(), Refine::MutualInformation);
    refuses::<Refine, _>("expected error or mutual-information");
    assert_eq!("rk4".parse::<IntegratorKind>().unwrap(), IntegratorKind::Rk4);
    assert_eq!("rk45".parse::<IntegratorKind>().unwrap(), IntegratorKind::RK45);
    refuses::<IntegratorKind, _>("expected rk4 or rk45");
    for p in PlantName::ALL {
        assert_eq!(p.to_string().parse::<PlantName>().unwrap(), p);
    }
    refuses::<PlantName, _>("expected cartpole, cartpole-physical, wip, manipulator or pendulum");
}
