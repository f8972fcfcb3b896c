//! Byte transport under the bus: a serial port, or an in-memory mock in tests.

use std::io;
use std::time::{Duration, Instant};

/// A half- or full-duplex byte link to the motors.
///
/// The bus owns timing: it passes each `read` the time left before its overall
/// deadline, so implementations must not add their own retries or waits.
pub trait Transport {
    /// Sends all of `data`.
    fn write_all(&mut self, data: &[u8]) -> io::Result<()>;

    /// Reads what is available into `buf`, waiting at most `timeout` for the
    /// first byte. Returns `Ok(0)` if nothing arrived in time (not an error).
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize>;

    /// Drops any bytes received but not yet read (stale replies, noise).
    fn clear_input(&mut self) -> io::Result<()>;

    /// Port name for error messages (e.g. `/dev/ttyUSB0`).
    fn name(&self) -> String;

    /// The clock the bus measures its reply deadlines on: the monotonic wall clock for a
    /// real port (the default). A simulated transport returns its own time, advanced as
    /// `read` waits, so deadlines are exact and cost no real time.
    fn now(&self) -> Instant {
        Instant::now()
    }
}

impl<T: Transport + ?Sized> Transport for &mut T {
    fn write_all(&mut self, data: &[u8]) -> io::Result<()> {
        (**self).write_all(data)
    }
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        (**self).read(buf, timeout)
    }
    fn clear_input(&mut self) -> io::Result<()> {
        (**self).clear_input()
    }
    fn name(&self) -> String {
        (**self).name()
    }
    fn now(&self) -> Instant {
        (**self).now()
    }
}

/// Moves as many of the `queued` bytes as fit into `buf`, oldest first, and returns how
/// many: the read of an in-memory transport.
///
/// ```
/// let mut queued = vec![1, 2, 3];
/// let mut buf = [0u8; 2];
/// assert_eq!(deligrasp_dynamixel::transport::take_queued(&mut queued, &mut buf), 2);
/// assert_eq!((buf, queued), ([1, 2], vec![3]));
/// ```
pub fn take_queued(queued: &mut Vec<u8>, buf: &mut [u8]) -> usize {
    let n = buf.len().min(queued.len());
    for (slot, byte) in buf.iter_mut().zip(queued.drain(..n)) {
        *slot = byte;
    }
    n
}

/// Upper bound for one write; at 1 Mbps a full packet takes ~3 ms.
#[cfg(feature = "serial")]
const WRITE_TIMEOUT: Duration = Duration::from_millis(100);

#[cfg(feature = "serial")]
impl Transport for Box<dyn serialport::SerialPort> {
    fn write_all(&mut self, data: &[u8]) -> io::Result<()> {
        // serialport uses one timeout for reads and writes; reads shrink it to the
        // remaining deadline, so restore a sane value before writing.
        self.set_timeout(WRITE_TIMEOUT).map_err(io::Error::from)?;
        // No flush: the tty is unbuffered in user space, and flush() would
        // tcdrain(), adding latency on USB adapters.
        io::Write::write_all(self, data)
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        if buf.is_empty() {
            return Ok(0);
        }
        self.set_timeout(timeout).map_err(io::Error::from)?;
        match io::Read::read(self, buf) {
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut
                        | io::ErrorKind::WouldBlock
                        | io::ErrorKind::Interrupted
                ) =>
            {
                Ok(0)
            }
            Err(e) => Err(e),
        }
    }

    fn clear_input(&mut self) -> io::Result<()> {
        self.clear(serialport::ClearBuffer::Input)
            .map_err(io::Error::from)
    }

    fn name(&self) -> String {
        serialport::SerialPort::name(self.as_ref()).unwrap_or_else(|| "serial port".to_owned())
    }
}

/// Opens `path` at `baud_rate`, 8N1, no flow control (what Dynamixel adapters expect).
#[cfg(feature = "serial")]
pub fn open_serial(
    path: &str,
    baud_rate: u32,
) -> Result<Box<dyn serialport::SerialPort>, serialport::Error> {
    serialport::new(path, baud_rate)
        .data_bits(serialport::DataBits::Eight)
        .parity(serialport::Parity::None)
        .stop_bits(serialport::StopBits::One)
        .flow_control(serialport::FlowControl::None)
        .timeout(WRITE_TIMEOUT)
        .open()
}

/// FTDI latency timer of a `/dev/ttyUSB*` port in milliseconds, if the kernel exposes it.
///
/// The default of 16 ms dominates bus timing; 1 ms is the usual fix
/// (`echo 1 > /sys/bus/usb-serial/devices/ttyUSB0/latency_timer`).
pub fn ftdi_latency_timer_ms(path: &str) -> Option<u32> {
    let device = std::path::Path::new(path).file_name()?.to_str()?;
    let sysfs = format!("/sys/bus/usb-serial/devices/{device}/latency_timer");
    std::fs::read_to_string(sysfs).ok()?.trim().parse().ok()
}
