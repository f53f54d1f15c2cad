//! The serial link (DESIGN §9, paper §2 E, §3 H): the protocol as a pure codec ([`codec`]).
//! The transport over `serialport`, the robot emulator and the host side build on it; `link`
//! is the only module that will touch the serial port.

pub mod codec;
