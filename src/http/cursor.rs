//! `next_cursor` of `GET /v1/jobs`: opaque. The store pages by a global sequence number, which
//! would tell a tenant how many jobs everyone created; the cursor carries it encrypted and
//! signed for its tenant, with a fresh nonce each time, so it reveals no count, cannot be
//! forged or edited, and is refused (400) when another tenant presents it.
//!
//! The key comes from the tokens file (every API node reading it agrees); an open service has
//! one tenant, so it has nothing to hide from another and uses a fixed key.

use rand::RngCore;
use sha2::{Digest, Sha256};

const NONCE: usize = 8;
const TAG: usize = 8;

/// Key of the cursors of a service.
#[derive(Clone, Copy)]
pub struct CursorKey<'a>(pub &'a [u8; 32]);

impl CursorKey<'_> {
    pub fn encode(&self, tenant: &str, position: i64) -> String {
        let mut nonce = [0u8; NONCE];
        rand::thread_rng().fill_bytes(&mut nonce);
        let sealed = xor(position.to_be_bytes(), self.pad(tenant, &nonce));
        let tag = self.tag(tenant, &nonce, &sealed);
        let bytes: Vec<u8> = nonce.iter().chain(&sealed).chain(&tag).copied().collect();
        bytes.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The position of a cursor this key made for `tenant`; `None` for anything else.
    pub fn decode(&self, tenant: &str, cursor: &str) -> Option<i64> {
        if cursor.len() != 2 * (NONCE + 8 + TAG) || !cursor.is_ascii() {
            return None;
        }
        let bytes: Vec<u8> = (0..cursor.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&cursor[i..i + 2], 16).ok())
            .collect::<Option<_>>()?;
        let nonce: [u8; NONCE] = bytes[..NONCE].try_into().ok()?;
        let sealed: [u8; 8] = bytes[NONCE..NONCE + 8].try_into().ok()?;
        if self.tag(tenant, &nonce, &sealed)[..] != bytes[NONCE + 8..] {
            return None;
        }
        Some(i64::from_be_bytes(xor(sealed, self.pad(tenant, &nonce)))).filter(|&p| p >= 0)
    }

    fn pad(&self, tenant: &str, nonce: &[u8]) -> [u8; 8] {
        let digest = self.hash(b"pad", tenant, &[nonce]);
        digest[..8].try_into().expect("8 bytes")
    }

    fn tag(&self, tenant: &str, nonce: &[u8], sealed: &[u8]) -> [u8; TAG] {
        let digest = self.hash(b"tag", tenant, &[nonce, sealed]);
        digest[..TAG].try_into().expect("8 bytes")
    }

    fn hash(&self, purpose: &[u8], tenant: &str, parts: &[&[u8]]) -> [u8; 32] {
        let mut hasher = Sha256::new();
        hasher.update(self.0);
        hasher.update(purpose);
        hasher.update((tenant.len() as u64).to_be_bytes());
        hasher.update(tenant.as_bytes());
        for part in parts {
            hasher.update(part);
        }
        hasher.finalize().into()
    }
}

fn xor(a: [u8; 8], b: [u8; 8]) -> [u8; 8] {
    std::array::from_fn(|i| a[i] ^ b[i])
}

/// The key of an open service (one tenant).
pub const OPEN_KEY: [u8; 32] = *b"beamopt open service cursor key!";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cursors_round_trip_for_their_tenant_only() {
        let key = [7u8; 32];
        let key = CursorKey(&key);
        let cursor = key.encode("alice", 41);
        assert_eq!(key.decode("alice", &cursor), Some(41));
        assert_eq!(key.decode("bob", &cursor), None);
        assert_eq!(CursorKey(&[8u8; 32]).decode("alice", &cursor), None);
        assert_eq!(cursor.len(), 48);
        assert!(cursor.parse::<i64>().is_err(), "{cursor}");
    }

    #[test]
    fn cursors_do_not_repeat_and_edits_are_refused() {
        let key = CursorKey(&OPEN_KEY);
        let (one, two) = (key.encode("t", 5), key.encode("t", 5));
        assert_ne!(one, two, "a fresh nonce each time: equal positions do not show");
        let mut edited = one.clone().into_bytes();
        edited[20] = if edited[20] == b'0' { b'1' } else { b'0' };
        assert_eq!(key.decode("t", std::str::from_utf8(&edited).unwrap()), None);
        for junk in ["", "-1", "5", "zz", &"0".repeat(48), &"é".repeat(24)] {
            assert_eq!(key.decode("t", junk), None, "{junk}");
        }
    }
}
