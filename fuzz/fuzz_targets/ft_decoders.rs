//! Arbitrary bytes never panic the F/T decoders: the ATI process images, the Net F/T request and
//! record codecs, and the per-cycle decoders (both scalars) fed a stream of arbitrary chunks.
//! Invariants checked on the way: a decodable image re-encodes to the same bytes, and a valid
//! sample has a finite wrench and a healthy status.
#![no_main]

use endoctl::Instant;
use endoctl::ft::{
    AtiDecoder, AtiInputs, AtiOutputs, AtiScaling, ForceUnit, NetFtDecoder, NetFtRecord,
    NetFtRequest, TorqueUnit,
};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(inputs) = AtiInputs::decode(data) {
        assert_eq!(&inputs.encode()[..], data);
    }
    let _ = AtiOutputs::decode(data);
    let _ = NetFtRequest::decode(data);
    if let Ok(record) = NetFtRecord::decode(data) {
        assert_eq!(&record.encode()[..], data);
    }

    // The first bytes choose the calibration, the rest is a stream of images and records.
    let (head, rest) = data.split_at(data.len().min(10));
    let mut h = [0u8; 10];
    h[..head.len()].copy_from_slice(head);
    let cpf = i32::from_le_bytes([h[0], h[1], h[2], h[3]]);
    let cpt = i32::from_le_bytes([h[4], h[5], h[6], h[7]]);
    let units = (
        [
            ForceUnit::PoundForce,
            ForceUnit::Newton,
            ForceUnit::KiloPoundForce,
            ForceUnit::KiloNewton,
            ForceUnit::KilogramForce,
        ][usize::from(h[8] % 5)],
        [
            TorqueUnit::PoundForceInch,
            TorqueUnit::PoundForceFoot,
            TorqueUnit::NewtonMetre,
            TorqueUnit::NewtonMillimetre,
            TorqueUnit::KilogramForceCentimetre,
            TorqueUnit::KiloNewtonMetre,
        ][usize::from(h[9] % 6)],
    );
    let (Ok(s64), Ok(s32)) = (
        AtiScaling::<f64>::new(cpf, cpt, units.0, units.1),
        AtiScaling::<f32>::new(cpf, cpt, units.0, units.1),
    ) else {
        return;
    };
    let mut ati64 = AtiDecoder::new(s64);
    let mut ati32 = AtiDecoder::new(s32);
    let mut net = NetFtDecoder::new(s64);
    let mut t = 0u64;
    let mut at = 0usize;
    while at < rest.len() {
        // Chunk lengths around the valid ones, so that both paths are exercised.
        let len = [32usize, 36, 31, 37, 8][rest[at] as usize % 5];
        let chunk = &rest[at + 1..rest.len().min(at + 1 + len)];
        at += 1 + len;
        t += 2_000;
        let now = Instant::from_micros(t);
        for sample in [ati64.decode(now, chunk), net.decode(now, chunk)] {
            if sample.is_valid() {
                assert!(sample.wrench.is_some_and(|w| w.is_finite()));
                assert!(sample.status.is_some_and(|s| s.is_healthy()));
            }
            let _ = sample.to_controller_input();
        }
        let s = ati32.decode(now, chunk);
        if s.is_valid() {
            assert!(s.wrench.is_some_and(|w| w.is_finite()));
        }
    }
});
