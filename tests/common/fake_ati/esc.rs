//! The fake's EtherCAT slave controller: a 64 KiB register image answering datagrams at
//! position 0 of the ring (auto-increment, configured, broadcast and logical addressing), with
//! working counters as an ESC counts them (+1 read, +1 write, +3 read-write), the SII interface,
//! the AL state machine, sync managers (mailbox full flags, read-only status bytes) and FMMUs.
//! The ESC has no distributed clock: the DC registers (0x0900–0x09FF) are absent and never count.

pub const REG_STATION: u16 = 0x0010;
pub const REG_AL_CONTROL: u16 = 0x0120;
pub const REG_AL_STATUS: u16 = 0x0130;
pub const REG_AL_CODE: u16 = 0x0134;
pub const REG_DL_STATUS: u16 = 0x0110;
pub const REG_SII_CONTROL: u16 = 0x0502;
pub const REG_SII_ADDRESS: u16 = 0x0504;
pub const REG_SII_DATA: u16 = 0x0508;
pub const REG_FMMU: u16 = 0x0600;
pub const REG_SM: u16 = 0x0800;

pub const INIT: u8 = 1;
pub const PRE_OP: u8 = 2;
pub const SAFE_OP: u8 = 4;
pub const OP: u8 = 8;

/// SII control: 8-byte reads supported, idle.
const SII_IDLE: u16 = 0x0040;
/// SII control bit 15: the EEPROM interface is busy.
const SII_BUSY: u16 = 0x8000;

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Access {
    Read,
    Write,
    ReadWrite,
}

pub struct Esc {
    pub mem: Vec<u8>,
    pub eeprom: Vec<u8>,
    /// (start, length) of SM0..SM3 as the EEPROM describes them; used to validate transitions.
    pub expected_sms: [(u16, u16); 4],
    /// Set when the master completed a write of the SM0 mailbox: the application serves it.
    pub mailbox_written: bool,
    /// Datagram commands seen, by command code (diagnostics for the tests).
    pub commands_seen: [u32; 16],
    /// A dead EEPROM: every read command leaves the SII busy bit set, forever.
    pub eeprom_stuck_busy: bool,
}

impl Esc {
    pub fn new(eeprom: Vec<u8>, expected_sms: [(u16, u16); 4]) -> Self {
        let mut esc = Self {
            mem: vec![0; 0x1_0000],
            eeprom,
            expected_sms,
            mailbox_written: false,
            commands_seen: [0; 16],
            eeprom_stuck_busy: false,
        };
        esc.mem[0x0000] = 0x11; // type
        esc.mem[0x0004] = 8; // FMMUs
        esc.mem[0x0005] = 8; // sync managers
        // 0x0008 feature flags: no DC.
        esc.put16(REG_DL_STATUS, 0x0210); // link and signal on port 0
        esc.put16(REG_SII_CONTROL, SII_IDLE);
        esc.mem[REG_AL_STATUS as usize] = INIT;
        esc
    }

    pub fn get16(&self, addr: u16) -> u16 {
        let a = addr as usize;
        u16::from_le_bytes([self.mem[a], self.mem[a + 1]])
    }

    pub fn put16(&mut self, addr: u16, value: u16) {
        let a = addr as usize;
        self.mem[a..a + 2].copy_from_slice(&value.to_le_bytes());
    }

    pub fn al_state(&self) -> u8 {
        self.mem[REG_AL_STATUS as usize] & 0x0F
    }

    /// Forces the AL state, as the sensor's application would (e.g. a watchdog dropping to
    /// SAFE-OP with the error flag and a status code).
    pub fn force_state(&mut self, state: u8, error_code: Option<u16>) {
        let error = if error_code.is_some() { 0x10 } else { 0 };
        self.mem[REG_AL_STATUS as usize] = state | error;
        self.put16(REG_AL_CODE, error_code.unwrap_or(0));
    }

    pub fn sm(&self, n: u16) -> (u16, u16, bool) {
        let base = REG_SM + 8 * n;
        (
            self.get16(base),
            self.get16(base + 2),
            self.mem[(base + 6) as usize] & 0x01 != 0,
        )
    }

    fn sm_status_addr(n: u16) -> usize {
        (REG_SM + 8 * n + 5) as usize
    }

    pub fn set_mailbox_full(&mut self, n: u16, full: bool) {
        let a = Self::sm_status_addr(n);
        if full {
            self.mem[a] |= 0x08;
        } else {
            self.mem[a] &= !0x08;
        }
    }

    fn is_dc(addr: u16) -> bool {
        (0x0900..0x0A00).contains(&addr)
    }

    /// Handles one datagram addressed to (or passing through) this sub-device. Returns the new
    /// working counter.
    pub fn datagram(&mut self, cmd: u8, adp: &mut u16, ado: u16, data: &mut [u8], wkc: u16) -> u16 {
        if let Some(n) = self.commands_seen.get_mut(cmd as usize) {
            *n += 1;
        }
        let station = self.get16(REG_STATION);
        match cmd {
            0x00 => wkc,
            // APRD, APWR, APRW: addressed when the position counter is 0 on arrival.
            0x01..=0x03 => {
                let here = *adp == 0;
                *adp = adp.wrapping_add(1);
                if here {
                    self.physical(Self::access(cmd - 0x01), ado, data, wkc, false)
                } else {
                    wkc
                }
            }
            // FPRD, FPWR, FPRW
            0x04..=0x06 => {
                if *adp == station {
                    self.physical(Self::access(cmd - 0x04), ado, data, wkc, false)
                } else {
                    wkc
                }
            }
            // BRD, BWR, BRW
            0x07..=0x09 => {
                *adp = adp.wrapping_add(1);
                self.physical(Self::access(cmd - 0x07), ado, data, wkc, true)
            }
            // LRD, LWR, LRW
            0x0A..=0x0C => {
                let logical = u32::from(*adp) | (u32::from(ado) << 16);
                self.logical(Self::access(cmd - 0x0A), logical, data, wkc)
            }
            // ARMW, FRMW: this sub-device is the only one, so it is the one that reads.
            0x0D => {
                let here = *adp == 0;
                *adp = adp.wrapping_add(1);
                if here {
                    self.physical(Access::Read, ado, data, wkc, false)
                } else {
                    wkc
                }
            }
            0x0E => {
                if *adp == station {
                    self.physical(Access::Read, ado, data, wkc, false)
                } else {
                    wkc
                }
            }
            _ => wkc,
        }
    }

    fn access(k: u8) -> Access {
        match k {
            0 => Access::Read,
            1 => Access::Write,
            _ => Access::ReadWrite,
        }
    }

    fn physical(
        &mut self,
        access: Access,
        ado: u16,
        data: &mut [u8],
        wkc: u16,
        broadcast: bool,
    ) -> u16 {
        if Self::is_dc(ado) {
            return wkc;
        }
        let written = data.to_vec();
        let mut wkc = wkc;
        if matches!(access, Access::Read | Access::ReadWrite) {
            for (i, byte) in data.iter_mut().enumerate() {
                let value = self.mem[ado.wrapping_add(i as u16) as usize];
                *byte = if broadcast { *byte | value } else { value };
            }
            self.after_read(ado, data.len());
            wkc += 1;
        }
        if matches!(access, Access::Write | Access::ReadWrite) {
            self.write(ado, &written);
            wkc += if access == Access::ReadWrite { 2 } else { 1 };
        }
        wkc
    }

    fn overlaps(start: u16, len: usize, reg: u16, reg_len: usize) -> bool {
        let (s, e) = (start as usize, start as usize + len);
        let (rs, re) = (reg as usize, reg as usize + reg_len);
        s < re && rs < e
    }

    fn after_read(&mut self, start: u16, len: usize) {
        // Reading the last byte of the read mailbox empties it.
        let (mb_start, mb_len, enabled) = self.sm(1);
        if enabled && mb_len > 0 && Self::overlaps(start, len, mb_start + mb_len - 1, 1) {
            self.set_mailbox_full(1, false);
        }
    }

    fn write(&mut self, start: u16, bytes: &[u8]) {
        // Sync manager status bytes are read-only for the master.
        let statuses: Vec<(usize, u8)> = (0..16u16)
            .map(Self::sm_status_addr)
            .map(|a| (a, self.mem[a]))
            .collect();
        for (i, b) in bytes.iter().enumerate() {
            self.mem[start.wrapping_add(i as u16) as usize] = *b;
        }
        for (a, v) in statuses {
            self.mem[a] = v;
        }
        let len = bytes.len();
        if Self::overlaps(start, len, REG_AL_CONTROL, 1) {
            self.al_control();
        }
        if Self::overlaps(start, len, REG_SII_CONTROL, 2) {
            self.sii_command();
        }
        let (mb_start, mb_len, enabled) = self.sm(0);
        if enabled && mb_len > 0 && Self::overlaps(start, len, mb_start + mb_len - 1, 1) {
            self.mailbox_written = true;
        }
    }

    fn sii_command(&mut self) {
        let control = self.get16(REG_SII_CONTROL);
        if control & 0x0100 != 0 {
            let word = self.get16(REG_SII_ADDRESS) as usize;
            for i in 0..8 {
                let b = self.eeprom.get(word * 2 + i).copied().unwrap_or(0xFF);
                self.mem[REG_SII_DATA as usize + i] = b;
            }
        }
        if self.eeprom_stuck_busy {
            self.put16(REG_SII_CONTROL, SII_IDLE | SII_BUSY);
            return;
        }
        // Reads complete at once; writes to the EEPROM are not supported by the fake.
        let error = if control & 0x0200 != 0 { 0x2000 } else { 0 };
        self.put16(REG_SII_CONTROL, SII_IDLE | error);
    }

    fn sms_match(&self, range: core::ops::Range<u16>) -> bool {
        range.into_iter().all(|n| {
            let (start, len, enabled) = self.sm(n);
            let (want_start, want_len) = self.expected_sms[n as usize];
            enabled && start == want_start && len == want_len
        })
    }

    fn al_control(&mut self) {
        let control = self.mem[REG_AL_CONTROL as usize];
        let requested = control & 0x0F;
        let ack = control & 0x10 != 0;
        let current = self.al_state();
        let status = self.mem[REG_AL_STATUS as usize];
        if status & 0x10 != 0 && !ack && requested != INIT {
            return; // an error must be acknowledged first
        }
        let refuse = |esc: &mut Self, code: u16| esc.force_state(current, Some(code));
        match requested {
            INIT => self.force_state(INIT, None),
            PRE_OP => {
                if self.sms_match(0..2) {
                    self.force_state(PRE_OP, None)
                } else {
                    refuse(self, 0x0016) // invalid mailbox configuration
                }
            }
            SAFE_OP if current == PRE_OP || current == SAFE_OP || current == OP => {
                if !self.sms_match(2..3) {
                    refuse(self, 0x001D) // invalid output configuration
                } else if !self.sms_match(3..4) {
                    refuse(self, 0x001E) // invalid input configuration
                } else {
                    self.force_state(SAFE_OP, None)
                }
            }
            OP if current == SAFE_OP || current == OP => self.force_state(OP, None),
            _ => refuse(self, 0x0011), // invalid requested state change
        }
    }

    /// Logical addressing through the FMMUs. Write FMMUs act only in OP (the application ignores
    /// outputs in SAFE-OP, so an LRW then counts only its read).
    fn logical(&mut self, access: Access, logical: u32, data: &mut [u8], wkc: u16) -> u16 {
        let written = data.to_vec();
        let (mut read, mut write) = (false, false);
        for n in 0..16u16 {
            let base = (REG_FMMU + 16 * n) as usize;
            let f = &self.mem[base..base + 16];
            if f[12] & 0x01 == 0 {
                continue;
            }
            let log_start = u32::from_le_bytes([f[0], f[1], f[2], f[3]]);
            let len = u32::from(u16::from_le_bytes([f[4], f[5]]));
            let phys = u16::from_le_bytes([f[8], f[9]]);
            let (reads, writes) = (f[11] & 0x01 != 0, f[11] & 0x02 != 0);
            for (i, byte) in data.iter_mut().enumerate() {
                let l = logical.wrapping_add(i as u32);
                if l < log_start || l >= log_start + len {
                    continue;
                }
                let p = phys.wrapping_add((l - log_start) as u16) as usize;
                if reads && matches!(access, Access::Read | Access::ReadWrite) {
                    *byte = self.mem[p];
                    read = true;
                }
                if writes
                    && matches!(access, Access::Write | Access::ReadWrite)
                    && self.al_state() == OP
                {
                    self.mem[p] = written[i];
                    write = true;
                }
            }
        }
        wkc + u16::from(read)
            + match (access, write) {
                (Access::ReadWrite, true) => 2,
                (Access::Write, true) => 1,
                _ => 0,
            }
    }
}
