//! The serial link (DESIGN §9, paper §2 E, §3 H): the protocol as a pure codec ([`codec`]),
//! byte transports behind one seam ([`transport`]: serial ports, pseudo-terminals, in-memory
//! pipes), the robot firmware emulator ([`robot`]) and the host side ([`host`]). `link` is the
//! only module that touches a serial port.

pub mod codec;
pub mod host;
pub mod robot;
pub mod transport;
pub mod tune;
