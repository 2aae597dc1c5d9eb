//! Peak memory of the running process.

/// Peak resident set size of this process in bytes (`VmHWM` of `/proc/self/status`); `None`
/// where the file does not exist (not Linux) or has no such line.
pub fn peak_rss_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    parse_vm_hwm(&text)
}

/// The `VmHWM:  1234 kB` line of a `/proc/<pid>/status` text, in bytes.
pub fn parse_vm_hwm(status: &str) -> Option<u64> {
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let mut parts = line["VmHWM:".len()..].split_whitespace();
    let value: u64 = parts.next()?.parse().ok()?;
    match parts.next() {
        Some("kB") | None => Some(value * 1024),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vm_hwm_is_parsed_and_bad_text_is_none() {
        assert_eq!(
            parse_vm_hwm("Name:\tx\nVmHWM:\t   2048 kB\n"),
            Some(2048 * 1024)
        );
        assert_eq!(parse_vm_hwm("VmHWM: lots\n"), None);
        assert_eq!(parse_vm_hwm(""), None);
        if cfg!(target_os = "linux") {
            // this test process holds at least a megabyte
            assert!(peak_rss_bytes().unwrap() > 1 << 20);
        }
    }
}
