//! Property tests of the F/T codecs (no_std part): round trips of the ATI process images and the
//! Net F/T datagrams, scaling against the defining formula for both scalars, the wrapping
//! counter, the bias pulse length, and the decoder's validity rules on arbitrary images.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use endoctl::Instant;
use endoctl::ft::{
    AtiDecoder, AtiInputs, AtiOutputs, AtiScaling, AtiStatus, BiasSequencer, CalibrationLayout,
    FtFault, NetFtCommand, NetFtDecoder, NetFtRecord, NetFtRequest, SampleSequence, SequenceError,
};
use proptest::prelude::*;

fn scaling<T: endoctl::Real>(cpf: i32, cpt: i32, fcode: u8, tcode: u8) -> AtiScaling<T> {
    AtiScaling::from_codes(CalibrationLayout::Ati2040, fcode, tcode, cpf, cpt).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn input_image_round_trips(counts in any::<[i32; 6]>(), status in any::<u32>(), counter in any::<u32>()) {
        let inputs = AtiInputs { counts, status: AtiStatus::from_raw(status), sample_counter: counter };
        prop_assert_eq!(AtiInputs::decode(&inputs.encode()), Ok(inputs));
    }

    #[test]
    fn any_32_bytes_decode_and_re_encode_identically(bytes in any::<[u8; 32]>()) {
        let inputs = AtiInputs::decode(&bytes).unwrap();
        prop_assert_eq!(inputs.encode(), bytes);
        // Little-endian word layout.
        prop_assert_eq!(inputs.sample_counter, u32::from_le_bytes(bytes[28..32].try_into().unwrap()));
        prop_assert_eq!(inputs.counts[3], i32::from_le_bytes(bytes[12..16].try_into().unwrap()));
    }

    #[test]
    fn wrong_lengths_never_decode(bytes in proptest::collection::vec(any::<u8>(), 0..80)) {
        prop_assert_eq!(AtiInputs::decode(&bytes).is_ok(), bytes.len() == 32);
        prop_assert_eq!(AtiOutputs::decode(&bytes).is_ok(), bytes.len() == 8);
        prop_assert_eq!(NetFtRecord::decode(&bytes).is_ok(), bytes.len() == 36);
    }

    #[test]
    fn output_image_round_trips(calibration in 0u8..=15, bias in any::<bool>()) {
        let out = AtiOutputs::new(calibration).unwrap().with_bias(bias);
        let bytes = out.encode();
        prop_assert_eq!(AtiOutputs::decode(&bytes), Ok(out));
        prop_assert_eq!(u32::from_le_bytes(bytes[0..4].try_into().unwrap()), u32::from(bias) | (u32::from(calibration) << 8));
        prop_assert_eq!(&bytes[4..8], &[0u8; 4]); // Control 2 = 0
    }

    #[test]
    fn netft_record_round_trips(bytes in any::<[u8; 36]>()) {
        let record = NetFtRecord::decode(&bytes).unwrap();
        prop_assert_eq!(record.encode(), bytes);
        prop_assert_eq!(record.rdt_sequence, u32::from_be_bytes(bytes[0..4].try_into().unwrap()));
        prop_assert_eq!(record.counts[0], i32::from_be_bytes(bytes[12..16].try_into().unwrap()));
    }

    #[test]
    fn netft_request_round_trips(k in 0usize..3, count in any::<u32>()) {
        let command = [NetFtCommand::Stop, NetFtCommand::StartStreaming, NetFtCommand::Bias][k];
        let request = NetFtRequest { command, sample_count: count };
        prop_assert_eq!(NetFtRequest::decode(&request.encode()), Ok(request));
    }

    #[test]
    fn scaling_follows_counts_over_cpf(counts in any::<[i32; 6]>(), cpf in 1i32.., cpt in 1i32.., fcode in 1u8..=5, tcode in 1u8..=6) {
        let s64 = scaling::<f64>(cpf, cpt, fcode, tcode);
        let s32 = scaling::<f32>(cpf, cpt, fcode, tcode);
        let (f, t) = s64.to_si(&counts);
        let (f32_, t32) = s32.to_si(&counts);
        for i in 0..3 {
            let want_f = f64::from(counts[i]) / f64::from(cpf) * s64.force_unit().newtons();
            let want_t = f64::from(counts[i + 3]) / f64::from(cpt) * s64.torque_unit().newton_metres();
            prop_assert!((f[i] - want_f).abs() <= 1e-12 * want_f.abs().max(1e-300));
            prop_assert!((t[i] - want_t).abs() <= 1e-12 * want_t.abs().max(1e-300));
            prop_assert!(f[i].is_finite() && t[i].is_finite());
            // f32 within its precision of the f64 result.
            prop_assert!((f64::from(f32_[i]) - f[i]).abs() <= 1e-6 * f[i].abs() + 1e-30);
            prop_assert!((f64::from(t32[i]) - t[i]).abs() <= 1e-6 * t[i].abs() + 1e-30);
        }
    }

    // F2: integer counts, CPF/CPT >= 1 and the listed units bound |F| by 2^31 x 4448.2 N and the
    // smallest non-zero value by 0.001 / 2^31: every result is finite and zero or normal, in f32
    // too, so no NaN, infinity or subnormal can leave the codec.
    #[test]
    fn scaled_values_are_finite_and_never_subnormal(counts in any::<[i32; 6]>(), cpf in 1i32.., cpt in 1i32.., fcode in 1u8..=5, tcode in 1u8..=6) {
        let (f, t) = scaling::<f32>(cpf, cpt, fcode, tcode).to_si(&counts);
        for x in f.iter().chain(t.iter()) {
            prop_assert!(x.is_finite() && (*x == 0.0 || x.is_normal()), "{x}");
        }
        let (f, t) = scaling::<f64>(cpf, cpt, fcode, tcode).to_si(&counts);
        for x in f.iter().chain(t.iter()) {
            prop_assert!(x.is_finite() && (*x == 0.0 || x.is_normal()), "{x}");
        }
    }

    #[test]
    fn counter_advances_modulo_2_32(start in any::<u32>(), advance in 1u32..=u32::MAX / 2) {
        let mut seq = SampleSequence::new();
        prop_assert_eq!(seq.observe(start), Ok(None));
        let next = start.wrapping_add(advance);
        prop_assert_eq!(seq.observe(next), Ok(Some(advance)));
        prop_assert_eq!(seq.observe(next), Err(SequenceError::Stuck { counter: next }));
    }

    #[test]
    fn bias_pulse_has_the_configured_length(cycles in 1u16..2000, idle in 0usize..50) {
        let mut bias = BiasSequencer::new(cycles).unwrap();
        for _ in 0..idle {
            prop_assert!(!bias.step());
        }
        bias.request();
        let high = (0..usize::from(cycles) + 100).filter(|_| bias.step()).count();
        prop_assert_eq!(high, usize::from(cycles));
    }

    // F1, F6: whatever the image, a sample is valid only if healthy, in range and fresh, and the
    // controller input carries the status through.
    #[test]
    fn decoder_validity_rules(images in proptest::collection::vec(any::<[u8; 32]>(), 1..8)) {
        let mut dec = AtiDecoder::<f64>::new(scaling(1_000_000, 1_000_000, 2, 3))
            .with_max_counts([i32::MAX; 6]).unwrap();
        let mut last: Option<u32> = None;
        for image in &images {
            let inputs = AtiInputs::decode(image).unwrap();
            let sample = dec.decode(Instant::ZERO, image);
            let status = inputs.status;
            // Fresh: first sample, or an advance of 1 ..= 2^31 - 1 modulo 2^32 (anything else is
            // a stuck or backwards counter).
            let fresh = last.is_none_or(|prev| {
                (1..=u32::MAX / 2).contains(&inputs.sample_counter.wrapping_sub(prev))
            });
            last = Some(inputs.sample_counter);
            let full = inputs.counts.iter().any(|c| c.unsigned_abs() >= i32::MAX.unsigned_abs());
            prop_assert_eq!(sample.is_valid(), status.is_healthy() && fresh && !full);
            prop_assert!(sample.wrench.unwrap().is_finite());
            match (sample.fault, sample.to_controller_input()) {
                (None, Some(input)) => prop_assert!(!input.saturated && !input.fault),
                (Some(FtFault::SensorFault { .. }), Some(input)) => prop_assert!(input.fault),
                (Some(FtFault::Saturated { .. } | FtFault::FullScale { .. }), Some(input)) => prop_assert!(input.saturated),
                (Some(FtFault::Stale(_)), None) => {}
                other => prop_assert!(false, "unexpected {:?}", other),
            }
        }
    }

    #[test]
    fn netft_decoder_never_accepts_a_bad_status(records in proptest::collection::vec(any::<[u8; 36]>(), 1..8)) {
        let mut dec = NetFtDecoder::<f32>::new(scaling(1_000_000, 1_000_000, 2, 3));
        for bytes in &records {
            let sample = dec.decode(Instant::ZERO, bytes);
            let record = NetFtRecord::decode(bytes).unwrap();
            if record.status != 0 {
                prop_assert!(!sample.is_valid());
            }
            prop_assert!(sample.wrench.unwrap().is_finite());
        }
    }
}
