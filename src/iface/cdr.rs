//! Hand-written CDR encoder for the messages trifuse writes (bags, golden comparison).
//!
//! Plain CDR (OMG CDR / XCDR1, little endian) as DDS and rosbag2 store it: a 4-byte
//! encapsulation header `00 01 00 00`, then the fields in .msg order, each primitive
//! aligned to its own size counted from the end of that header; a string is a u32 length
//! including the NUL, the bytes and the NUL; a sequence is a u32 count and its elements;
//! a fixed array is its elements. No trailing padding (what `cdr_encoding` writes, so the
//! bytes equal those RustDDS publishes; a unit test checks every type against it).
//!
//! Why not serde: the generic serializer grows its `Vec` field by field and costs
//! ~0.7 us per `sensor_msgs/Imu`; this writes the same bytes into a reused buffer in a
//! few tens of ns (`benches/trifuse.rs`, group `cdr`).

use super::msgs::{
    Clock, DiagnosticArray, DiagnosticStatus, Header, Imu, KeyValue, MagneticField, Quaternion,
    QuaternionStamped, SerialChunk, Temperature, TfMessage, Time, Transform, TransformStamped,
    Vector3,
};

/// Writes CDR into a caller-owned buffer.
pub struct CdrWriter<'a> {
    out: &'a mut Vec<u8>,
    /// Index of the first body byte (alignment origin).
    origin: usize,
}

impl<'a> CdrWriter<'a> {
    /// Clears `out` and writes the encapsulation header.
    pub fn new(out: &'a mut Vec<u8>) -> Self {
        out.clear();
        out.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
        CdrWriter { out, origin: 4 }
    }

    /// Writes the encapsulation header after what `out` holds: one more message in a
    /// buffer of several (aligned from its own start).
    pub fn append(out: &'a mut Vec<u8>) -> Self {
        out.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
        let origin = out.len();
        CdrWriter { out, origin }
    }

    fn align(&mut self, n: usize) {
        let pos = self.out.len() - self.origin;
        let pad = (n - pos % n) % n;
        // Most fields are aligned already: no call into `resize` for them.
        if pad != 0 {
            self.out.resize(self.out.len() + pad, 0);
        }
    }
    pub fn u8(&mut self, v: u8) {
        self.out.push(v);
    }
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.out.extend_from_slice(&v.to_le_bytes());
    }
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.out.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.out.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64s(&mut self, v: &[f64]) {
        self.align(8);
        // One resize and fixed-size stores: no capacity check per element (a
        // sensor_msgs/Imu is 37 doubles; this is most of its encoding). Measured: a
        // reserve and one `extend_from_slice` per element is 2.7x slower.
        let start = self.out.len();
        self.out.resize(start + v.len() * 8, 0);
        for (dst, x) in self.out[start..].chunks_exact_mut(8).zip(v) {
            dst.copy_from_slice(&x.to_le_bytes());
        }
    }
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.out.extend_from_slice(s.as_bytes());
        self.out.push(0);
    }
    pub fn bytes(&mut self, b: &[u8]) {
        self.u32(b.len() as u32);
        self.out.extend_from_slice(b);
    }
    /// Sequence length prefix.
    pub fn len(&mut self, n: usize) {
        self.u32(n as u32);
    }
}

/// A message this module can encode.
pub trait CdrEncode {
    fn encode(&self, w: &mut CdrWriter);

    /// Encodes into `out` (cleared first), reusing its allocation.
    fn encode_into(&self, out: &mut Vec<u8>) {
        let mut w = CdrWriter::new(out);
        self.encode(&mut w);
    }
    /// Encodes after what `out` holds (`CdrWriter::append`).
    fn encode_append(&self, out: &mut Vec<u8>) {
        let mut w = CdrWriter::append(out);
        self.encode(&mut w);
    }
    fn to_cdr_vec(&self) -> Vec<u8> {
        let mut v = Vec::with_capacity(512);
        self.encode_into(&mut v);
        v
    }
}

impl CdrEncode for Time {
    fn encode(&self, w: &mut CdrWriter) {
        w.i32(self.sec);
        w.u32(self.nanosec);
    }
}
impl CdrEncode for Header {
    fn encode(&self, w: &mut CdrWriter) {
        self.stamp.encode(w);
        w.string(&self.frame_id);
    }
}
impl CdrEncode for Quaternion {
    fn encode(&self, w: &mut CdrWriter) {
        w.f64s(&[self.x, self.y, self.z, self.w]);
    }
}
impl CdrEncode for Vector3 {
    fn encode(&self, w: &mut CdrWriter) {
        w.f64s(&[self.x, self.y, self.z]);
    }
}
impl CdrEncode for Imu {
    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        // After the header every field is a double: the 37 of them are one aligned run,
        // written in one go (half the encoding's time against six runs).
        let mut v = [0.0; 37];
        let (o, a, l) = (
            &self.orientation,
            &self.angular_velocity,
            &self.linear_acceleration,
        );
        v[..4].copy_from_slice(&[o.x, o.y, o.z, o.w]);
        v[4..13].copy_from_slice(&self.orientation_covariance);
        v[13..16].copy_from_slice(&[a.x, a.y, a.z]);
        v[16..25].copy_from_slice(&self.angular_velocity_covariance);
        v[25..28].copy_from_slice(&[l.x, l.y, l.z]);
        v[28..37].copy_from_slice(&self.linear_acceleration_covariance);
        w.f64s(&v);
    }
}
impl CdrEncode for MagneticField {
    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        // One run of 12 doubles, as for Imu.
        let m = &self.magnetic_field;
        let mut v = [0.0; 12];
        v[..3].copy_from_slice(&[m.x, m.y, m.z]);
        v[3..].copy_from_slice(&self.magnetic_field_covariance);
        w.f64s(&v);
    }
}
impl CdrEncode for Temperature {
    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        w.f64(self.temperature);
        w.f64(self.variance);
    }
}
impl CdrEncode for QuaternionStamped {
    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        self.quaternion.encode(w);
    }
}
impl CdrEncode for SerialChunk {
    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        w.bytes(&self.data);
    }
}
impl CdrEncode for KeyValue {
    fn encode(&self, w: &mut CdrWriter) {
        w.string(&self.key);
        w.string(&self.value);
    }
}
impl CdrEncode for DiagnosticStatus {
    fn encode(&self, w: &mut CdrWriter) {
        w.u8(self.level);
        w.string(&self.name);
        w.string(&self.message);
        w.string(&self.hardware_id);
        w.len(self.values.len());
        for v in &self.values {
            v.encode(w);
        }
    }
}
impl CdrEncode for DiagnosticArray {
    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        w.len(self.status.len());
        for s in &self.status {
            s.encode(w);
        }
    }
}
impl CdrEncode for Transform {
    fn encode(&self, w: &mut CdrWriter) {
        self.translation.encode(w);
        self.rotation.encode(w);
    }
}
impl CdrEncode for TransformStamped {
    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        w.string(&self.child_frame_id);
        self.transform.encode(w);
    }
}
impl CdrEncode for TfMessage {
    fn encode(&self, w: &mut CdrWriter) {
        w.len(self.transforms.len());
        for t in &self.transforms {
            t.encode(w);
        }
    }
}
impl CdrEncode for Clock {
    fn encode(&self, w: &mut CdrWriter) {
        self.clock.encode(w);
    }
}

/// CDR (little endian) with the 4-byte encapsulation header, byte-equal to what RustDDS
/// puts on the wire (this module).
pub fn to_cdr<T: CdrEncode>(msg: &T) -> Vec<u8> {
    msg.to_cdr_vec()
}

/// Inverse of [`to_cdr`] (replay, tests).
pub fn from_cdr<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, cdr_encoding::Error> {
    if bytes.len() < 4 || bytes[..2] != [0x00, 0x01] {
        return Err(cdr_encoding::Error::Message(
            "not little-endian CDR (encapsulation header)".into(),
        ));
    }
    cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(&bytes[4..]).map(|(v, _)| v)
}

/// Reads the fields of a little-endian CDR body in order (the direct readers below).
struct CdrReader<'a> {
    body: &'a [u8],
    i: usize,
}

impl<'a> CdrReader<'a> {
    fn new(bytes: &'a [u8]) -> Result<Self, cdr_encoding::Error> {
        if bytes.len() < 4 || bytes[..2] != [0x00, 0x01] {
            return Err(cdr_encoding::Error::Message(
                "not little-endian CDR (encapsulation header)".into(),
            ));
        }
        Ok(CdrReader {
            body: &bytes[4..],
            i: 0,
        })
    }
    fn short() -> cdr_encoding::Error {
        cdr_encoding::Error::Message("CDR: the message ends early".into())
    }
    /// `n` bytes aligned to `align`.
    fn take(&mut self, align: usize, n: usize) -> Result<&'a [u8], cdr_encoding::Error> {
        let at = self.i.next_multiple_of(align);
        let b = at
            .checked_add(n)
            .and_then(|end| self.body.get(at..end))
            .ok_or_else(Self::short)?;
        self.i = at + n;
        Ok(b)
    }
    fn u32(&mut self) -> Result<u32, cdr_encoding::Error> {
        let b = self.take(4, 4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn f64(&mut self) -> Result<f64, cdr_encoding::Error> {
        let b = self.take(8, 8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(f64::from_le_bytes(a))
    }
    fn time(&mut self) -> Result<Time, cdr_encoding::Error> {
        let sec = self.u32()? as i32;
        Ok(Time {
            sec,
            nanosec: self.u32()?,
        })
    }
    /// A string's bytes without its terminating NUL (which a CDR string counts).
    fn string_bytes(&mut self) -> Result<&'a [u8], cdr_encoding::Error> {
        let n = self.u32()? as usize;
        match self.take(1, n)?.split_last() {
            Some((0, text)) => Ok(text),
            _ => Err(cdr_encoding::Error::Message(
                "CDR: a string without its terminating NUL".into(),
            )),
        }
    }
}

/// `trifuse_msgs/SerialChunk` from CDR, read directly: serde visits a byte sequence one
/// byte at a time, 4 % of a replay's time for its serial chunks (perf, issue 26.3).
/// The same result and errors as [`from_cdr`] (tested against it).
pub fn serial_chunk_from_cdr(
    bytes: &[u8],
) -> Result<crate::iface::msgs::SerialChunk, cdr_encoding::Error> {
    let mut r = CdrReader::new(bytes)?;
    let stamp = r.time()?;
    let frame_id = std::str::from_utf8(r.string_bytes()?)
        .map_err(|e| cdr_encoding::Error::Message(format!("CDR: {e}")))?
        .to_string();
    let n = r.u32()? as usize;
    let data = r.take(1, n)?.to_vec();
    Ok(crate::iface::msgs::SerialChunk {
        header: crate::iface::msgs::Header { stamp, frame_id },
        data,
    })
}

/// The stamp and quaternion of a `geometry_msgs/QuaternionStamped` (the recorded ground
/// truth, one per sample), read directly: serde built the frame id's `String` for each,
/// 4 % of a replay's time in allocation and UTF-8 checks (perf, session 18). The frame
/// id is skipped unchecked: the truth is the quaternion. A cut message is refused, as
/// [`from_cdr`] refuses it (tested against it).
pub fn quaternion_stamped_from_cdr(
    bytes: &[u8],
) -> Result<(Time, Quaternion), cdr_encoding::Error> {
    let mut r = CdrReader::new(bytes)?;
    let stamp = r.time()?;
    r.string_bytes()?;
    let (x, y, z) = (r.f64()?, r.f64()?, r.f64()?);
    Ok((
        stamp,
        Quaternion {
            x,
            y,
            z,
            w: r.f64()?,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The direct reader agrees with serde's on every length of data and of the port's
    /// name, and refuses every cut of a message, as serde does.
    #[test]
    fn serial_chunks_read_directly_as_serde_reads_them() {
        use crate::iface::msgs::SerialChunk;
        for port_len in 0..6 {
            for n in [0usize, 1, 3, 4, 5, 41, 164] {
                let m = SerialChunk {
                    header: Header {
                        stamp: Time {
                            sec: -3,
                            nanosec: 999_999_999,
                        },
                        frame_id: "p".repeat(port_len),
                    },
                    data: (0..n).map(|i| i as u8).collect(),
                };
                let bytes = m.to_cdr_vec();
                assert_eq!(serial_chunk_from_cdr(&bytes).unwrap(), m);
                assert_eq!(from_cdr::<SerialChunk>(&bytes).unwrap(), m);
                for cut in 0..bytes.len() {
                    assert!(serial_chunk_from_cdr(&bytes[..cut]).is_err(), "{cut}");
                }
            }
        }
    }

    /// The truth reader agrees with serde's on every length of the frame id, and
    /// refuses every cut of a message, as serde does.
    #[test]
    fn ground_truth_read_directly_as_serde_reads_it() {
        for frame_len in 0..10 {
            let m = QuaternionStamped {
                header: Header {
                    stamp: Time {
                        sec: 7,
                        nanosec: 123,
                    },
                    frame_id: "w".repeat(frame_len),
                },
                quaternion: Quaternion {
                    x: 0.1,
                    y: -0.2,
                    z: 0.3,
                    w: 0.9,
                },
            };
            let bytes = m.to_cdr_vec();
            let serde: QuaternionStamped = from_cdr(&bytes).unwrap();
            assert_eq!(serde, m);
            let (stamp, q) = quaternion_stamped_from_cdr(&bytes).unwrap();
            assert_eq!((stamp, q), (m.header.stamp, m.quaternion));
            for cut in 0..bytes.len() {
                assert!(quaternion_stamped_from_cdr(&bytes[..cut]).is_err(), "{cut}");
                assert!(
                    from_cdr::<QuaternionStamped>(&bytes[..cut]).is_err(),
                    "{cut}"
                );
            }
        }
    }

    #[test]
    fn imu_cdr_layout() {
        let m = Imu {
            header: Header {
                stamp: Time { sec: 1, nanosec: 2 },
                frame_id: "imu_link".into(),
            },
            ..Imu::default()
        };
        let b = to_cdr(&m);
        // Alignment counts from the body, after the 4-byte encapsulation: stamp 8, string
        // length 4, "imu_link\0" 9 = 21, padded to 24; then 4 + 9 + 3 + 9 + 3 + 9 = 37 doubles.
        assert_eq!(b.len(), 4 + 24 + 37 * 8);
        assert_eq!(&b[4..12], &[1, 0, 0, 0, 2, 0, 0, 0]);
        assert_eq!(from_cdr::<Imu>(&b).unwrap(), m);
    }

    use serde::Serialize;

    fn serde_cdr<T: Serialize>(m: &T) -> Vec<u8> {
        let mut out = vec![0x00, 0x01, 0x00, 0x00];
        cdr_encoding::to_writer::<T, byteorder::LittleEndian, _>(&mut out, m).unwrap();
        out
    }

    fn header(frame: &str) -> Header {
        Header {
            stamp: Time {
                sec: 1_765_000_000,
                nanosec: 123_456_789,
            },
            frame_id: frame.into(),
        }
    }

    /// Every type, with strings of every length mod 4 (each alignment case), byte-equal
    /// to the serde encoder RustDDS uses.
    #[test]
    fn equals_serde_encoder() {
        for frame in ["", "a", "ab", "abc", "imu_link", "robot1/imu_link"] {
            let imu = Imu {
                header: header(frame),
                orientation: Quaternion {
                    x: 0.1,
                    y: -0.2,
                    z: 0.3,
                    w: 0.9,
                },
                orientation_covariance: [1.5; 9],
                angular_velocity: Vector3 {
                    x: 1.0,
                    y: 2.0,
                    z: 3.0,
                },
                angular_velocity_covariance: [-1.0; 9],
                linear_acceleration: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: 9.81,
                },
                linear_acceleration_covariance: [2.5e-3; 9],
            };
            assert_eq!(imu.to_cdr_vec(), serde_cdr(&imu), "Imu {frame:?}");
            let mag = MagneticField {
                header: header(frame),
                magnetic_field: Vector3 {
                    x: 2e-5,
                    y: 0.0,
                    z: -4e-5,
                },
                magnetic_field_covariance: [1e-14; 9],
            };
            assert_eq!(mag.to_cdr_vec(), serde_cdr(&mag), "MagneticField");
            let t = Temperature {
                header: header(frame),
                temperature: 31.5,
                variance: 0.0018,
            };
            assert_eq!(t.to_cdr_vec(), serde_cdr(&t), "Temperature");
            let q = QuaternionStamped {
                header: header(frame),
                quaternion: Quaternion::default(),
            };
            assert_eq!(q.to_cdr_vec(), serde_cdr(&q), "QuaternionStamped");
            for n in [0, 1, 5, 41, 164] {
                let c = SerialChunk {
                    header: header(frame),
                    data: (0..n).map(|i| i as u8).collect(),
                };
                assert_eq!(c.to_cdr_vec(), serde_cdr(&c), "SerialChunk {n}");
            }
            let d = DiagnosticArray {
                header: header(frame),
                status: vec![
                    DiagnosticStatus {
                        level: 1,
                        name: format!("trifuse: {frame}"),
                        message: "ok".into(),
                        hardware_id: frame.into(),
                        values: vec![
                            KeyValue {
                                key: "frame rate".into(),
                                value: "819.2".into(),
                            },
                            KeyValue {
                                key: frame.into(),
                                value: String::new(),
                            },
                        ],
                    },
                    DiagnosticStatus::default(),
                ],
            };
            assert_eq!(d.to_cdr_vec(), serde_cdr(&d), "DiagnosticArray");
            let tf = TfMessage {
                transforms: vec![
                    TransformStamped {
                        header: header(frame),
                        child_frame_id: format!("{frame}x"),
                        transform: Transform {
                            translation: Vector3 {
                                x: 1.0,
                                y: 2.0,
                                z: 3.0,
                            },
                            rotation: Quaternion::default(),
                        },
                    },
                    TransformStamped::default(),
                ],
            };
            assert_eq!(tf.to_cdr_vec(), serde_cdr(&tf), "TFMessage");
        }
        let c = Clock {
            clock: Time { sec: 5, nanosec: 6 },
        };
        assert_eq!(c.to_cdr_vec(), serde_cdr(&c));
    }

    #[test]
    fn buffer_is_reused_and_cleared() {
        let mut buf = Vec::new();
        let m = QuaternionStamped::default();
        m.encode_into(&mut buf);
        let first = buf.clone();
        m.encode_into(&mut buf);
        assert_eq!(buf, first);
    }
}
