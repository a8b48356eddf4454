//! The NMEA driver's hot path allocates nothing per sentence (issue 11): after a warm-up
//! that sizes the buffers, reading, decoding and fusing thousands of mixed sentences
//! (GGA, RMC, VTG, HDT, GSA, GSV, garbage, bad checksums) through [`Gps::read_some`] makes
//! no heap allocation at all. Counted by a global allocator that counts the allocations of
//! the thread that asks it to.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

use backseat_drivers::gps::{Gps, GpsCore, NmeaSettings};
use backseat_drivers::testio::ChunkedReader;
use backseat_protocols::msg::Reading;
use backseat_protocols::nmea0183::checksum;

struct Counting;

static ALLOCS: AtomicU64 = AtomicU64::new(0);

thread_local! {
    static COUNT: Cell<bool> = const { Cell::new(false) };
}

// SAFETY: forwards to the system allocator unchanged; only counts.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNT.with(Cell::get) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: the caller's contract is the system allocator's.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: `p` came from `alloc` above, i.e. from the system allocator.
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if COUNT.with(Cell::get) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: as for `alloc` and `dealloc`.
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn line(body: &str) -> String {
    format!("${body}*{:02X}\r\n", checksum(body.as_bytes()))
}

fn epoch(i: usize) -> String {
    let mut s = String::new();
    s += &line(&format!(
        "GPGGA,1235{:02}.00,4807.{:06},N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
        i % 60,
        i % 1_000_000
    ));
    s += &line("GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W,A");
    s += &line("GPVTG,054.7,T,034.4,M,005.5,N,010.2,K,A");
    s += &line("HEHDT,10.5,T");
    s += &line("GPGSA,A,3,4,5,,9,12,,,24,,,,,2.5,1.3,2.1");
    s += &line("GPGSV,1,1,04,05,40,083,46,12,20,200,40,24,60,300,45,09,10,010,30");
    s += "\x01garbage\u{ff}$GPHDT,1,T*00\r\n";
    s
}

#[test]
fn reading_decoding_and_fusing_allocate_nothing_per_sentence() {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let warm: String = (0..50).map(epoch).collect();
    let hot: String = (50..5050).map(epoch).collect();
    let settings = NmeaSettings::new("tcp:127.0.0.1:1".parse().unwrap());
    let mut stream = warm.into_bytes();
    stream.extend_from_slice(hot.as_bytes());
    rt.block_on(async move {
        let mut gps = Gps::new(ChunkedReader::new(stream, 1000), GpsCore::new(&settings));
        let mut out: Vec<Reading> = Vec::with_capacity(64);
        let mut fixes = 0;
        loop {
            // Count from the end of the warm-up epochs on (sizing the buffers is allowed).
            if gps.core().decoder.stats().sentences >= 50 * 6 {
                COUNT.with(|c| c.set(true));
            }
            let r = gps.read_some(&mut out).await;
            fixes += out.iter().filter(|r| matches!(r, Reading::Fix(_))).count();
            out.clear();
            if r.is_err() {
                break;
            }
        }
        COUNT.with(|c| c.set(false));
        assert_eq!(fixes, 5050, "one fix per epoch");
        let st = gps.core().decoder.stats();
        assert_eq!(st.sentences, 5050 * 6);
        assert!(st.rejected >= 5050, "{st:?}");
    });
    let n = ALLOCS.load(Ordering::Relaxed);
    assert_eq!(n, 0, "{n} allocations on the hot path");
}
