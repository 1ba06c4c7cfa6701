//! An in-process fake ATI EtherCAT F/T sub-device for hardware-free tests, put on ethercrab's
//! "wire" through the driver's `FrameTransport` hook (which feeds ethercrab's `PduTx`/`PduRx`).
//!
//! - [`esc`]: the slave controller (registers, datagrams, working counters, SII, AL states, sync
//!   managers, FMMUs);
//! - [`sii`]: the EEPROM image (identity, mailbox, strings, general, FMMU, SM, PDO categories);
//! - [`coe`]: the object dictionary and the SDO server;
//! - this file: the sensor application (scripted wrench in SI → counts, status bits, sample
//!   counter, bias on Control 1 bit 0) and fault injection.
//!
//! `FAKE_ATI_TRACE=1` prints every EtherCAT payload the fake receives.
#![allow(dead_code)]

pub mod coe;
pub mod esc;
pub mod sii;

use std::collections::VecDeque;
use std::io;
use std::sync::{Arc, Mutex};

use endoctl::host::drivers::ethercat::FrameTransport;

use coe::{Dictionary, SdoRequest};
use esc::Esc;

/// Which calibration object the fake serves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// EtherCAT F/T: 0x2040, unit codes from 1.
    Ati2040,
    /// Axia: 0x2021, unit codes from 0.
    Axia2021,
}

#[derive(Clone, Debug)]
pub struct FakeConfig {
    pub vendor: u32,
    pub product: u32,
    pub layout: Layout,
    pub force_code: u8,
    pub torque_code: u8,
    /// N per force unit, N·m per torque unit of those codes (to turn SI into counts).
    pub force_unit_si: f64,
    pub torque_unit_si: f64,
    pub counts_per_force: i32,
    pub counts_per_torque: i32,
    pub max_counts: [i32; 6],
    /// Bytes each max-counts entry is served with (4 = DINT; 2 = a 16-bit object; the spec does
    /// not say which the real sensor uses).
    pub max_counts_width: usize,
    pub serial: [u8; 8],
}

impl FakeConfig {
    /// A Mini40 behind the EtherCAT F/T box: 0x2040, force in lbf (code 1), torque in N·mm
    /// (code 4), deliberately not 1,000,000 counts per unit so the scaling is exercised.
    pub fn mini40() -> Self {
        Self {
            vendor: 0x0000_0732,
            product: 0x2648_3052,
            layout: Layout::Ati2040,
            force_code: 1,
            torque_code: 4,
            force_unit_si: 4.448_221_615_260_5,
            torque_unit_si: 0.001,
            counts_per_force: 453_592,
            counts_per_torque: 1_000,
            // ±20 N ≈ 4.5 lbf on Fx, Fy; ±60 N on Fz; ±1 N·m = 1000 N·mm on torques.
            max_counts: [
                2_039_510, 2_039_510, 6_118_530, 1_000_000, 1_000_000, 1_000_000,
            ],
            max_counts_width: 4,
            serial: *b"FT24077\0",
        }
    }

    /// An Axia80-EC: 0x2021 with N (code 1) and N·m (code 2).
    pub fn axia() -> Self {
        Self {
            layout: Layout::Axia2021,
            force_code: 1,
            torque_code: 2,
            force_unit_si: 1.0,
            torque_unit_si: 1.0,
            counts_per_force: 1_000_000,
            counts_per_torque: 1_000_000,
            max_counts: [
                200_000_000,
                200_000_000,
                500_000_000,
                8_000_000,
                8_000_000,
                8_000_000,
            ],
            ..Self::mini40()
        }
    }
}

pub struct FakeAti {
    pub config: FakeConfig,
    pub esc: Esc,
    pub dict: Dictionary,
    /// The load on the sensor: force N, torque N·m, in the sensor frame.
    pub force: [f64; 3],
    pub torque: [f64; 3],
    /// Status word bits the sensor reports (28–31 and product bits).
    pub status: u32,
    pub counter: u32,
    /// The sample counter stops advancing (the sensor's DSP hung).
    pub frozen: bool,
    /// Tare offset in counts, captured on the rising edge of the bias bit.
    pub bias_counts: [i64; 6],
    bias_bit: bool,
    /// Control 1 as seen at each cyclic exchange in OP.
    pub control_seen: Vec<u32>,
    /// Drop the reply to the next N cyclic frames (the frame was processed, the answer lost).
    pub drop_cyclic_replies: u32,
    /// Do not process the next N cyclic LRW datagrams at all (working counter stays short).
    pub skip_cyclic: u32,
    /// Never answer SDO uploads of this index (SDO timeout).
    pub silent_index: Option<u16>,
    pub sdo_log: Vec<SdoRequest>,
    pub cyclic_frames: u32,
}

impl FakeAti {
    pub fn new(config: FakeConfig) -> Self {
        let eeprom = sii::image(&sii::Identity {
            vendor: config.vendor,
            product: config.product,
            revision: 0x0001_0111,
            serial: 24_077,
        });
        let sms = [
            (sii::MBX_OUT, sii::MBX_LEN),
            (sii::MBX_IN, sii::MBX_LEN),
            (sii::SM_OUTPUTS, 8),
            (sii::SM_INPUTS, 32),
        ];
        let mut dict = Dictionary::default();
        dict.set(0x1000, 0, &0x0000_0000u32.to_le_bytes());
        dict.set(0x1018, 0, &[4]);
        dict.set(0x1018, 1, &config.vendor.to_le_bytes());
        dict.set(0x1018, 2, &config.product.to_le_bytes());
        dict.set(0x1C12, 0, &[1]);
        dict.set(0x1C12, 1, &0x1601u16.to_le_bytes());
        dict.set(0x1C13, 0, &[1]);
        dict.set(0x1C13, 1, &0x1A00u16.to_le_bytes());
        dict.set(0x1601, 0, &[2]);
        dict.set(0x1601, 1, &0x7010_0120u32.to_le_bytes());
        dict.set(0x1601, 2, &0x7010_0220u32.to_le_bytes());
        dict.set(0x1A00, 0, &[8]);
        for s in 1..=6u32 {
            dict.set(0x1A00, s as u8, &(0x6000_0020u32 | (s << 8)).to_le_bytes());
        }
        dict.set(0x1A00, 7, &0x6010_0020u32.to_le_bytes());
        dict.set(0x1A00, 8, &0x6020_0020u32.to_le_bytes());
        let (index, units, max, cpf) = match config.layout {
            Layout::Ati2040 => (0x2040u16, 0x29u8, 0x2Bu8, 0x31u8),
            Layout::Axia2021 => (0x2021, 0x2F, 0x31, 0x37),
        };
        if config.layout == Layout::Ati2040 {
            dict.set(index, 0x01, &config.serial);
        }
        dict.set(index, units, &[config.force_code]);
        dict.set(index, units + 1, &[config.torque_code]);
        for (i, m) in config.max_counts.iter().enumerate() {
            let width = config.max_counts_width;
            dict.set(index, max + i as u8, &m.to_le_bytes()[..width]);
        }
        dict.set(index, cpf, &config.counts_per_force.to_le_bytes());
        dict.set(index, cpf + 1, &config.counts_per_torque.to_le_bytes());
        Self {
            config,
            esc: Esc::new(eeprom, sms),
            dict,
            force: [0.0; 3],
            torque: [0.0; 3],
            status: 0,
            counter: 1000,
            frozen: false,
            bias_counts: [0; 6],
            bias_bit: false,
            control_seen: Vec::new(),
            drop_cyclic_replies: 0,
            skip_cyclic: 0,
            silent_index: None,
            sdo_log: Vec::new(),
            cyclic_frames: 0,
        }
    }

    /// The counts the sensor would report for the current load (before tare).
    pub fn raw_counts(&self) -> [i64; 6] {
        let c = &self.config;
        let f = |n: f64| (n / c.force_unit_si * f64::from(c.counts_per_force)).round() as i64;
        let t = |nm: f64| (nm / c.torque_unit_si * f64::from(c.counts_per_torque)).round() as i64;
        [
            f(self.force[0]),
            f(self.force[1]),
            f(self.force[2]),
            t(self.torque[0]),
            t(self.torque[1]),
            t(self.torque[2]),
        ]
    }

    fn input_image(&self) -> [u8; 32] {
        let raw = self.raw_counts();
        let mut out = [0u8; 32];
        for i in 0..6 {
            let counts = (raw[i] - self.bias_counts[i]).clamp(i32::MIN as i64, i32::MAX as i64);
            out[i * 4..i * 4 + 4].copy_from_slice(&(counts as i32).to_le_bytes());
        }
        out[24..28].copy_from_slice(&self.status.to_le_bytes());
        out[28..32].copy_from_slice(&self.counter.to_le_bytes());
        out
    }

    /// The sensor application before a cyclic exchange: a new sample in the input buffer.
    fn before_cycle(&mut self) {
        if !self.frozen {
            self.counter = self.counter.wrapping_add(1);
        }
        let image = self.input_image();
        let at = sii::SM_INPUTS as usize;
        self.esc.mem[at..at + 32].copy_from_slice(&image);
    }

    /// The sensor application after a cyclic exchange: read Control 1, tare on a rising edge.
    fn after_cycle(&mut self) {
        if self.esc.al_state() != esc::OP {
            return;
        }
        let at = sii::SM_OUTPUTS as usize;
        let control = u32::from_le_bytes(self.esc.mem[at..at + 4].try_into().unwrap());
        self.control_seen.push(control);
        let bias = control & 1 != 0;
        if bias && !self.bias_bit {
            self.bias_counts = self.raw_counts();
        }
        self.bias_bit = bias;
    }

    fn serve_mailbox(&mut self) {
        if !self.esc.mailbox_written {
            return;
        }
        self.esc.mailbox_written = false;
        let (start, len, _) = self.esc.sm(0);
        let request = self.esc.mem[start as usize..(start + len) as usize].to_vec();
        let (out_start, out_len, _) = self.esc.sm(1);
        if let Some((seen, reply)) = coe::serve(&self.dict, &request, out_len as usize) {
            self.sdo_log.push(seen);
            if self.silent_index == Some(seen.index) {
                return;
            }
            let at = out_start as usize;
            self.esc.mem[at..at + reply.len()].copy_from_slice(&reply);
            self.esc.set_mailbox_full(1, true);
        }
    }

    /// Processes one Ethernet frame; returns the reply the ring sends back, if any.
    pub fn handle_frame(&mut self, frame: &[u8]) -> Option<Vec<u8>> {
        if frame.len() < 16 || frame[12..14] != [0x88, 0xA4] {
            return None;
        }
        let mut reply = frame.to_vec();
        reply[6] |= 0x02; // the first ESC sets the locally administered bit of the source MAC
        let header = u16::from_le_bytes([reply[14], reply[15]]);
        let len = (header & 0x07FF) as usize;
        if header >> 12 != 1 || 16 + len > reply.len() {
            return None;
        }
        if std::env::var_os("FAKE_ATI_TRACE").is_some() {
            eprintln!("fake ATI <- {:02x?}", &reply[16..16 + len]);
        }
        let cyclic = reply[16] == 0x0C; // an LRW first: the driver's process-data frame
        let mut skip_lrw = false;
        if cyclic {
            self.cyclic_frames += 1;
            if self.skip_cyclic > 0 {
                self.skip_cyclic -= 1;
                skip_lrw = true;
            } else {
                self.before_cycle();
            }
        }
        let mut at = 16;
        loop {
            if at + 12 > 16 + len {
                return None;
            }
            let cmd = reply[at];
            let mut adp = u16::from_le_bytes([reply[at + 2], reply[at + 3]]);
            let ado = u16::from_le_bytes([reply[at + 4], reply[at + 5]]);
            let flags = u16::from_le_bytes([reply[at + 6], reply[at + 7]]);
            let dlen = (flags & 0x07FF) as usize;
            let data_at = at + 10;
            if data_at + dlen + 2 > 16 + len {
                return None;
            }
            let wkc_at = data_at + dlen;
            let wkc = u16::from_le_bytes([reply[wkc_at], reply[wkc_at + 1]]);
            let mut data = reply[data_at..wkc_at].to_vec();
            // A skipped LRW passes through unprocessed: its working counter stays short.
            let wkc = if skip_lrw && cmd == 0x0C {
                wkc
            } else {
                self.esc.datagram(cmd, &mut adp, ado, &mut data, wkc)
            };
            reply[at + 2..at + 4].copy_from_slice(&adp.to_le_bytes());
            reply[data_at..wkc_at].copy_from_slice(&data);
            reply[wkc_at..wkc_at + 2].copy_from_slice(&wkc.to_le_bytes());
            self.serve_mailbox();
            at = wkc_at + 2;
            if flags & 0x8000 == 0 {
                break;
            }
        }
        if cyclic && !skip_lrw {
            self.after_cycle();
            if self.drop_cyclic_replies > 0 {
                self.drop_cyclic_replies -= 1;
                return None;
            }
        }
        Some(reply)
    }
}

/// The link between the driver's TX/RX thread and a shared fake.
pub struct FakeLink {
    pub fake: Arc<Mutex<FakeAti>>,
    replies: VecDeque<Vec<u8>>,
}

impl FakeLink {
    pub fn new(fake: FakeAti) -> (Self, Arc<Mutex<FakeAti>>) {
        let fake = Arc::new(Mutex::new(fake));
        (
            Self {
                fake: Arc::clone(&fake),
                replies: VecDeque::new(),
            },
            fake,
        )
    }
}

impl FrameTransport for FakeLink {
    fn send(&mut self, frame: &[u8]) -> io::Result<()> {
        let reply = self.fake.lock().unwrap().handle_frame(frame);
        self.replies.extend(reply);
        Ok(())
    }

    fn recv(&mut self) -> io::Result<Option<Vec<u8>>> {
        Ok(self.replies.pop_front())
    }
}
