//! `serve`'s request reader and connection loop on arbitrary bytes, as a client would
//! send them on one connection (`serve::fuzz_request_head`): the first input byte picks
//! how many bytes each read gets (1 to 256), the rest is what the client sends. Nothing
//! may panic, every response is one the server gives without a build, and how the
//! bytes are split across reads changes none of the responses.

#![no_main]

use libfuzzer_sys::fuzz_target;
use morphmix::serve::fuzz_request_head;

fuzz_target!(|data: &[u8]| {
    let Some((&size, sent)) = data.split_first() else {
        return;
    };
    let statuses = fuzz_request_head(sent, usize::from(size) + 1);
    for status in &statuses {
        // 200: a request that routes; 408 never, since every byte arrives.
        assert!(matches!(status, 200 | 400 | 403 | 404 | 405 | 431), "status {status}");
    }
    assert_eq!(statuses, fuzz_request_head(sent, 4096), "the reads' sizes changed the responses");
});
