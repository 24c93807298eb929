//! Serial ports as the user recognises them: path, USB product name, VID:PID.

use serialport::{SerialPortType, available_ports};

/// The ST-LINK/V2-1 on the Nucleo-F767ZI, which carries the robot's UART.
pub const ST_LINK_VID_PID: (u16, u16) = (0x0483, 0x374B);

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortInfo {
    pub path: String,
    /// "STM32 STLink (0483:374B)" or "pty" or "serial".
    pub label: String,
    pub is_st_link: bool,
}

/// Ports the system knows, ST-LINKs first. An enumeration error gives an empty list: the user
/// can still type a path.
pub fn list() -> Vec<PortInfo> {
    let mut ports: Vec<PortInfo> = available_ports()
        .unwrap_or_default()
        .into_iter()
        .map(|p| {
            let (label, is_st_link) = match &p.port_type {
                SerialPortType::UsbPort(usb) => {
                    let name =
                        usb.product.clone().or_else(|| usb.manufacturer.clone()).unwrap_or_else(|| "USB serial".into());
                    (format!("{name} ({:04X}:{:04X})", usb.vid, usb.pid), (usb.vid, usb.pid) == ST_LINK_VID_PID)
                }
                SerialPortType::PciPort => ("PCI serial".into(), false),
                SerialPortType::BluetoothPort => ("Bluetooth".into(), false),
                SerialPortType::Unknown => ("serial".into(), false),
            };
            PortInfo { path: p.port_name, label, is_st_link }
        })
        .collect();
    ports.sort_by_key(|p| (!p.is_st_link, p.path.clone()));
    ports
}
