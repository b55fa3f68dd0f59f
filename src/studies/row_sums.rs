//! samples.sums: one line per row of samples.csv, `INDEX HASH` (the first 16 hex digits of the
//! SHA-256 of the row's bytes), appended after the rows it vouches for. A resume keeps the rows
//! whose bytes match their line, in order, and computes again from the first that does not (or
//! has none): a row changed on disk, or cut short by a crash, is never kept.

/// The file beside samples.csv.
pub(crate) const SUMS_FILE: &str = "samples.sums";

/// The line that vouches for the row `row` (its bytes, newline included) of sample `index`.
pub fn line(index: usize, row: &[u8]) -> String {
    format!("{index} {}\n", &crate::io::sha256_hex(row)[..16])
}

/// How much of a samples.csv (`samples`, whose header is `header` bytes long) its sums
/// (`sums`) vouch for, rows numbered from `first`: (rows, bytes of samples.csv, bytes of the
/// sums) of the longest prefix of whole rows that each match their line.
pub(crate) fn vouched(samples: &[u8], header: usize, sums: &[u8], first: usize) -> (usize, usize, usize) {
    let (mut rows, mut at, mut sums_at) = (0, header, 0);
    let mut expected = sums.split_inclusive(|&b| b == b'\n');
    for row in samples.get(header..).unwrap_or_default().split_inclusive(|&b| b == b'\n') {
        let whole = row.ends_with(b"\n");
        match expected.next() {
            Some(sum) if whole && sum == line(first + rows, row).as_bytes() => {
                rows += 1;
                at += row.len();
                sums_at += sum.len();
            }
            _ => break,
        }
    }
    (rows, at, sums_at)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_prefix_is_kept_up_to_the_first_row_that_does_not_match() {
        let head = b"index,x\n";
        let rows: [&[u8]; 3] = [b"4,1\n", b"5,2\n", b"6,3\n"];
        let samples: Vec<u8> = [&head[..], rows[0], rows[1], rows[2]].concat();
        let sums: String = rows.iter().enumerate().map(|(k, r)| line(4 + k, r)).collect();
        let all = vouched(&samples, head.len(), sums.as_bytes(), 4);
        assert_eq!(all, (3, samples.len(), sums.len()));
        // The second row edited: only the first is kept, and its sum.
        let edited = [&head[..], rows[0], b"5,9\n", rows[2]].concat();
        assert_eq!(vouched(&edited, head.len(), sums.as_bytes(), 4), (1, head.len() + 4, line(4, rows[0]).len()));
        // A row without its sum (a crash between the two appends), or cut short, is dropped.
        let short_sums = &sums.as_bytes()[..line(4, rows[0]).len()];
        assert_eq!(vouched(&samples, head.len(), short_sums, 4).0, 1);
        let cut = &samples[..samples.len() - 2];
        assert_eq!(vouched(cut, head.len(), sums.as_bytes(), 4).0, 2);
        // Sums of another slice of the design vouch for nothing.
        assert_eq!(vouched(&samples, head.len(), sums.as_bytes(), 0).0, 0);
        assert_eq!(line(7, b"x\n").len(), "7 ".len() + 16 + 1);
    }
}
