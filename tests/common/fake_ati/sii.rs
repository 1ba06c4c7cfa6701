//! The fake sensor's SII EEPROM image: identity, standard mailbox, and the strings, general, FMMU,
//! sync manager and PDO categories (ETG.1000.6 / ETG.2010 layout, little-endian words).

pub const MBX_OUT: u16 = 0x1000; // SM0: master → sensor
pub const MBX_IN: u16 = 0x1400; // SM1: sensor → master
pub const MBX_LEN: u16 = 128;
pub const SM_OUTPUTS: u16 = 0x1800; // SM2, 8 bytes
pub const SM_INPUTS: u16 = 0x1C00; // SM3, 32 bytes

pub struct Identity {
    pub vendor: u32,
    pub product: u32,
    pub revision: u32,
    pub serial: u32,
}

fn category(out: &mut Vec<u8>, kind: u16, mut data: Vec<u8>) {
    if data.len() % 2 == 1 {
        data.push(0);
    }
    out.extend_from_slice(&kind.to_le_bytes());
    out.extend_from_slice(&((data.len() / 2) as u16).to_le_bytes());
    out.extend_from_slice(&data);
}

fn put16(image: &mut [u8], word: usize, value: u16) {
    image[word * 2..word * 2 + 2].copy_from_slice(&value.to_le_bytes());
}

fn put32(image: &mut [u8], word: usize, value: u32) {
    image[word * 2..word * 2 + 4].copy_from_slice(&value.to_le_bytes());
}

/// A sync manager entry: start, length, control, status (skipped), enable, usage type.
fn sm(start: u16, len: u16, control: u8, usage: u8) -> [u8; 8] {
    let [s0, s1] = start.to_le_bytes();
    let [l0, l1] = len.to_le_bytes();
    [s0, s1, l0, l1, control, 0, 0x01, usage]
}

/// A PDO with its entries (index, sub-index, bit length).
fn pdo(index: u16, sm: u8, entries: &[(u16, u8, u8)]) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&index.to_le_bytes());
    out.extend_from_slice(&[entries.len() as u8, sm, 0, 0, 0, 0]);
    for &(i, s, bits) in entries {
        out.extend_from_slice(&i.to_le_bytes());
        out.extend_from_slice(&[s, 0, 0x04 /* INTEGER32 / UNSIGNED32 */, bits, 0, 0]);
    }
    out
}

pub fn image(id: &Identity) -> Vec<u8> {
    let mut e = vec![0u8; 128];
    put32(&mut e, 0x08, id.vendor);
    put32(&mut e, 0x0A, id.product);
    put32(&mut e, 0x0C, id.revision);
    put32(&mut e, 0x0E, id.serial);
    put16(&mut e, 0x18, MBX_OUT);
    put16(&mut e, 0x19, MBX_LEN);
    put16(&mut e, 0x1A, MBX_IN);
    put16(&mut e, 0x1B, MBX_LEN);
    put16(&mut e, 0x1C, 0x0004); // CoE
    put16(&mut e, 0x3E, 0x000F);
    put16(&mut e, 0x3F, 0x0001);

    let strings = ["ATI", "FTATI-ECAT", "ATI EtherCAT F/T Sensor"];
    let mut s = vec![strings.len() as u8];
    for text in strings {
        s.push(text.len() as u8);
        s.extend_from_slice(text.as_bytes());
    }
    category(&mut e, 10, s);

    let mut general = vec![0u8; 32];
    general[0] = 1; // group string
    general[2] = 2; // order string (ethercrab's device name)
    general[3] = 3; // name string
    general[5] = 0x07; // CoE: SDO, SDO info, PDO assign; no complete access
    category(&mut e, 30, general);

    category(&mut e, 40, vec![0x01, 0x02, 0x03, 0xFF]); // FMMU0 outputs, FMMU1 inputs, FMMU2 SM status

    let mut sms = Vec::new();
    sms.extend_from_slice(&sm(MBX_OUT, MBX_LEN, 0x26, 1));
    sms.extend_from_slice(&sm(MBX_IN, MBX_LEN, 0x22, 2));
    sms.extend_from_slice(&sm(SM_OUTPUTS, 8, 0x64, 3));
    sms.extend_from_slice(&sm(SM_INPUTS, 32, 0x20, 4));
    category(&mut e, 41, sms);

    let inputs: Vec<(u16, u8, u8)> = (1..=6)
        .map(|s| (0x6000, s, 32))
        .chain([(0x6010, 0, 32), (0x6020, 0, 32)])
        .collect();
    category(&mut e, 50, pdo(0x1A00, 3, &inputs));
    category(
        &mut e,
        51,
        pdo(0x1601, 2, &[(0x7010, 1, 32), (0x7010, 2, 32)]),
    );

    e.extend_from_slice(&0xFFFFu16.to_le_bytes());
    e.extend_from_slice(&0u16.to_le_bytes());
    e.resize(2048, 0xFF);
    e
}
