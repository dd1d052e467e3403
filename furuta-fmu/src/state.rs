//! Serialized FMU states (`fmi2SerializeFMUstate`): a [`Snapshot`] as bytes, little-endian:
//! the magic `furutaFS`, the format version (u32), the phase (u8, three bytes of padding), a
//! hash of the FMU's GUID (u64), the number of values (u64), the time and the values (f64).

use crate::instance::{Phase, Snapshot};

const MAGIC: &[u8; 8] = b"furutaFS";
const VERSION: u32 = 1;
const HEADER: usize = 8 + 4 + 4 + 8 + 8;

/// A 64-bit FNV-1a hash of the GUID.
fn guid_hash(guid: &str) -> u64 {
    guid.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The size of a snapshot's bytes.
pub fn size(s: &Snapshot) -> usize {
    HEADER + 8 * (1 + s.values.len())
}

/// A snapshot of the FMU with `guid` as bytes.
pub fn serialize(s: &Snapshot, guid: &str) -> Vec<u8> {
    let mut out = Vec::with_capacity(size(s));
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&[s.phase.code(), 0, 0, 0]);
    out.extend_from_slice(&guid_hash(guid).to_le_bytes());
    out.extend_from_slice(&(s.values.len() as u64).to_le_bytes());
    out.extend_from_slice(&s.t.to_le_bytes());
    for v in &s.values {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

fn word(bytes: &[u8], at: usize) -> [u8; 8] {
    let mut w = [0u8; 8];
    w.copy_from_slice(&bytes[at..at + 8]);
    w
}

/// The snapshot of bytes from [`serialize`] of the FMU with `guid`, with `expected` values.
///
/// # Errors
/// Bytes that are not a serialized state of this FMU.
pub fn deserialize(bytes: &[u8], guid: &str, expected: usize) -> Result<Snapshot, String> {
    if bytes.len() < HEADER + 8 || &bytes[..8] != MAGIC {
        return Err("the bytes are not a serialized state of a furuta FMU".into());
    }
    let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if version != VERSION {
        return Err(format!(
            "the serialized state has format {version}, this library reads {VERSION}"
        ));
    }
    let phase = Phase::from_code(bytes[12]).ok_or("the serialized state has no valid phase")?;
    if u64::from_le_bytes(word(bytes, 16)) != guid_hash(guid) {
        return Err("the serialized state belongs to another FMU (its GUID differs)".into());
    }
    let n = u64::from_le_bytes(word(bytes, 24));
    if n != expected as u64 || bytes.len() != HEADER + 8 * (1 + expected) {
        return Err(format!(
            "the serialized state has {n} values in {} bytes; this FMU's have {expected} values \
             in {} bytes",
            bytes.len(),
            HEADER + 8 * (1 + expected)
        ));
    }
    let t = f64::from_le_bytes(word(bytes, HEADER));
    let values = (0..expected)
        .map(|i| f64::from_le_bytes(word(bytes, HEADER + 8 * (1 + i))))
        .collect();
    Ok(Snapshot { phase, t, values })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_refusals() {
        let s = Snapshot {
            phase: Phase::Step,
            t: 0.125,
            values: vec![1.0, -0.0, f64::MIN_POSITIVE, 3.5e300],
        };
        let bytes = serialize(&s, "{a}");
        assert_eq!(bytes.len(), size(&s));
        let back = deserialize(&bytes, "{a}", 4).unwrap();
        assert_eq!(back, s);
        assert!(back.values[1].is_sign_negative());
        assert!(deserialize(&bytes, "{b}", 4)
            .unwrap_err()
            .contains("another FMU"));
        assert!(deserialize(&bytes, "{a}", 5)
            .unwrap_err()
            .contains("4 values"));
        assert!(deserialize(&bytes[..20], "{a}", 4).is_err());
        let mut bad = bytes.clone();
        bad[12] = 9;
        assert!(deserialize(&bad, "{a}", 4).unwrap_err().contains("phase"));
    }
}
