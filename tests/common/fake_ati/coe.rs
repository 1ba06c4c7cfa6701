//! The fake sensor's object dictionary and its CoE SDO server (expedited and normal uploads,
//! aborts), answering one mailbox request at a time.

use std::collections::BTreeMap;

pub const ABORT_NO_OBJECT: u32 = 0x0602_0000;
pub const ABORT_NO_SUBINDEX: u32 = 0x0609_0011;
pub const ABORT_READ_ONLY: u32 = 0x0601_0002;
pub const ABORT_NO_COMPLETE_ACCESS: u32 = 0x0601_0004;

#[derive(Default)]
pub struct Dictionary {
    objects: BTreeMap<u16, BTreeMap<u8, Vec<u8>>>,
}

impl Dictionary {
    pub fn set(&mut self, index: u16, sub: u8, value: &[u8]) {
        self.objects
            .entry(index)
            .or_default()
            .insert(sub, value.to_vec());
    }

    pub fn remove_object(&mut self, index: u16) {
        self.objects.remove(&index);
    }

    fn get(&self, index: u16, sub: u8) -> Result<&[u8], u32> {
        let object = self.objects.get(&index).ok_or(ABORT_NO_OBJECT)?;
        object.get(&sub).map(Vec::as_slice).ok_or(ABORT_NO_SUBINDEX)
    }
}

/// A CoE mailbox request as the fake saw it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SdoRequest {
    pub index: u16,
    pub sub: u8,
    pub upload: bool,
}

/// Parses the request in the write mailbox and builds the reply for the read mailbox (`len`
/// bytes, zero padded). `None` for anything that is not a CoE SDO request.
pub fn serve(dict: &Dictionary, request: &[u8], len: usize) -> Option<(SdoRequest, Vec<u8>)> {
    if request.len() < 16 {
        return None;
    }
    let mbx_type = request[5] & 0x0F;
    let counter = (request[5] >> 4) & 0x07;
    let service = u16::from_le_bytes([request[6], request[7]]) >> 12;
    if mbx_type != 0x03 || service != 0x02 {
        return None;
    }
    let command = request[8];
    let index = u16::from_le_bytes([request[9], request[10]]);
    let sub = request[11];
    let upload = command >> 5 == 0x02;
    let seen = SdoRequest { index, sub, upload };
    let mut payload = Vec::new();
    // CoE header: number 0, service 3 (SDO response).
    payload.extend_from_slice(&(0x03u16 << 12).to_le_bytes());
    let abort = |payload: &mut Vec<u8>, code: u32| {
        payload.push(0x80);
        payload.extend_from_slice(&index.to_le_bytes());
        payload.push(sub);
        payload.extend_from_slice(&code.to_le_bytes());
    };
    if command & 0x10 != 0 {
        abort(&mut payload, ABORT_NO_COMPLETE_ACCESS);
    } else if !upload {
        abort(&mut payload, ABORT_READ_ONLY);
    } else {
        match dict.get(index, sub) {
            Err(code) => abort(&mut payload, code),
            Ok(value) if value.len() <= 4 => {
                let unused = (4 - value.len()) as u8;
                payload.push(0x40 | (unused << 2) | 0x02 | 0x01);
                payload.extend_from_slice(&index.to_le_bytes());
                payload.push(sub);
                let mut data = [0u8; 4];
                data[..value.len()].copy_from_slice(value);
                payload.extend_from_slice(&data);
            }
            Ok(value) => {
                payload.push(0x40 | 0x01);
                payload.extend_from_slice(&index.to_le_bytes());
                payload.push(sub);
                payload.extend_from_slice(&(value.len() as u32).to_le_bytes());
                payload.extend_from_slice(value);
            }
        }
    }
    let mut reply = Vec::with_capacity(len);
    reply.extend_from_slice(&(payload.len() as u16).to_le_bytes());
    reply.extend_from_slice(&[0, 0, 0, 0x03 | (counter << 4)]);
    reply.extend_from_slice(&payload);
    assert!(reply.len() <= len, "SDO reply larger than the mailbox");
    reply.resize(len, 0);
    Some((seen, reply))
}
