//! Checkpoint chunking: which words go into which [`StateChunk`].

use core::fmt;

use crate::{CHUNK_WORDS, FaultCode, StateChunk};

/// Number of chunks of a state of `words` words: `ceil(words / CHUNK_WORDS)`, or `None`
/// if that exceeds `u16::MAX` (more than 2 097 120 words).
pub const fn state_chunks(words: u32) -> Option<u16> {
    let n = (words as u64).div_ceil(CHUNK_WORDS as u64);
    if n > u16::MAX as u64 {
        None
    } else {
        // Exact: `n <= u16::MAX` (checked just above; `TryFrom` is not usable in const).
        #[allow(clippy::cast_possible_truncation)]
        let n = n as u16;
        Some(n)
    }
}

/// Number of words in chunk `index` of a state of `words` words (`CHUNK_WORDS` for all
/// but the last chunk), or `None` if `index` is not a chunk of that state.
pub const fn chunk_len(words: u32, index: u16) -> Option<usize> {
    let total = match state_chunks(words) {
        Some(t) => t,
        None => return None,
    };
    if index >= total {
        return None;
    }
    let start = index as u64 * CHUNK_WORDS as u64;
    let left = words as u64 - start;
    Some(if left < CHUNK_WORDS as u64 {
        // Exact: `left < CHUNK_WORDS`, a `usize` (`TryFrom` is not usable in const).
        #[allow(clippy::cast_possible_truncation)]
        let left = left as usize;
        left
    } else {
        CHUNK_WORDS
    })
}

/// Why a [`StateChunk`] is not a well-formed chunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ChunkError {
    /// The state has more words than `u16::MAX` chunks can carry.
    TooManyWords {
        /// The state's word count.
        words: u32,
    },
    /// `total` is not `ceil(words / CHUNK_WORDS)`.
    TotalMismatch {
        /// The chunk's `total`.
        total: u16,
        /// `ceil(words / CHUNK_WORDS)`.
        expected: u16,
    },
    /// `index` is not below `total`.
    IndexOutOfRange {
        /// The chunk's index.
        index: u16,
        /// Number of chunks.
        total: u16,
    },
    /// `data.len()` is not the length of chunk `index`.
    LengthMismatch {
        /// The chunk's index.
        index: u16,
        /// Its `data.len()`.
        len: usize,
        /// The length chunk `index` must have.
        expected: usize,
    },
    /// The state a chunk was taken from or written to has another word count than the
    /// chunk says.
    WordsMismatch {
        /// The chunk's `words`.
        words: u32,
        /// The word count of the state.
        expected: u32,
    },
}

impl ChunkError {
    /// The [`FaultCode`] to report this error with: [`FaultCode::BadState`].
    pub const fn fault_code(&self) -> FaultCode {
        FaultCode::BadState
    }
}

impl fmt::Display for ChunkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ChunkError::TooManyWords { words } => write!(
                f,
                "state of {words} words needs more than {} chunks",
                u16::MAX
            ),
            ChunkError::TotalMismatch { total, expected } => write!(
                f,
                "chunk says the state has {total} chunks, its word count needs {expected}"
            ),
            ChunkError::IndexOutOfRange { index, total } => {
                write!(f, "chunk index {index} is not below the total {total}")
            }
            ChunkError::LengthMismatch {
                index,
                len,
                expected,
            } => write!(
                f,
                "chunk {index} carries {len} words, it must carry {expected}"
            ),
            ChunkError::WordsMismatch { words, expected } => write!(
                f,
                "chunk is for a state of {words} words, this state has {expected}"
            ),
        }
    }
}

impl core::error::Error for ChunkError {}

impl StateChunk {
    /// Chunk `index` of the whole state `state`, whose CRC ([`crate::crc32_words`] of
    /// `state`) the caller passes (compute it once for all chunks).
    ///
    /// # Errors
    /// [`ChunkError::TooManyWords`] if `state` needs more than `u16::MAX` chunks,
    /// [`ChunkError::IndexOutOfRange`] if there is no chunk `index`.
    pub fn from_state(state: &[u32], index: u16, crc: u32) -> Result<Self, ChunkError> {
        let words =
            u32::try_from(state.len()).map_err(|_| ChunkError::TooManyWords { words: u32::MAX })?;
        let total = state_chunks(words).ok_or(ChunkError::TooManyWords { words })?;
        if index >= total {
            return Err(ChunkError::IndexOutOfRange { index, total });
        }
        let start = index as usize * CHUNK_WORDS;
        let part = state
            .get(start..)
            .unwrap_or(&[])
            .iter()
            .take(CHUNK_WORDS)
            .copied();
        let mut data = heapless::Vec::new();
        for w in part {
            // Cannot fail: `take(CHUNK_WORDS)` bounds the count by the capacity.
            let _ = data.push(w);
        }
        Ok(StateChunk {
            index,
            total,
            words,
            data,
            crc,
        })
    }

    /// Checks the chunk's shape: `total == ceil(words / CHUNK_WORDS)`, `index < total`,
    /// `data.len()` = the length of chunk `index`. Does not check `crc` (that needs the
    /// whole state).
    ///
    /// # Errors
    /// The first inconsistency, as a [`ChunkError`].
    pub fn validate(&self) -> Result<(), ChunkError> {
        let expected =
            state_chunks(self.words).ok_or(ChunkError::TooManyWords { words: self.words })?;
        if self.total != expected {
            return Err(ChunkError::TotalMismatch {
                total: self.total,
                expected,
            });
        }
        let Some(len) = chunk_len(self.words, self.index) else {
            return Err(ChunkError::IndexOutOfRange {
                index: self.index,
                total: self.total,
            });
        };
        if self.data.len() != len {
            return Err(ChunkError::LengthMismatch {
                index: self.index,
                len: self.data.len(),
                expected: len,
            });
        }
        Ok(())
    }

    /// [`StateChunk::validate`], and that the chunk is for a state of `state_words` words.
    ///
    /// # Errors
    /// [`ChunkError::WordsMismatch`] or any error of `validate`.
    pub fn validate_for(&self, state_words: u32) -> Result<(), ChunkError> {
        if self.words != state_words {
            return Err(ChunkError::WordsMismatch {
                words: self.words,
                expected: state_words,
            });
        }
        self.validate()
    }

    /// Index of the first state word in this chunk: `CHUNK_WORDS * index`.
    pub const fn first_word(&self) -> usize {
        self.index as usize * CHUNK_WORDS
    }

    /// Whether this is the last chunk of the state (`index + 1 == total`).
    pub const fn is_last(&self) -> bool {
        self.index as u32 + 1 == self.total as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crc32_words;

    #[test]
    fn chunk_counts_round_up() {
        assert_eq!(state_chunks(0), Some(0));
        assert_eq!(state_chunks(1), Some(1));
        assert_eq!(state_chunks(32), Some(1));
        assert_eq!(state_chunks(33), Some(2));
        assert_eq!(state_chunks(65_535 * 32), Some(65_535));
        assert_eq!(state_chunks(65_535 * 32 + 1), None);
        assert_eq!(state_chunks(u32::MAX), None);
    }

    #[test]
    fn chunk_lengths_fill_all_but_last() {
        assert_eq!(chunk_len(70, 0), Some(32));
        assert_eq!(chunk_len(70, 1), Some(32));
        assert_eq!(chunk_len(70, 2), Some(6));
        assert_eq!(chunk_len(70, 3), None);
        assert_eq!(chunk_len(64, 1), Some(32));
        assert_eq!(chunk_len(0, 0), None);
    }

    #[test]
    fn chunks_of_a_state_reassemble_it() {
        let state: [u32; 70] =
            core::array::from_fn(|i| u32::try_from(i).unwrap().wrapping_mul(0x9E37_79B9));
        let crc = crc32_words(&state);
        let mut back = [0u32; 70];
        for index in 0..3u16 {
            let c = StateChunk::from_state(&state, index, crc).unwrap();
            assert_eq!(c.validate_for(70), Ok(()));
            assert_eq!(c.is_last(), index == 2);
            back[c.first_word()..c.first_word() + c.data.len()].copy_from_slice(&c.data);
        }
        assert_eq!(back, state);
        assert_eq!(crc32_words(&back), crc);
        assert_eq!(
            StateChunk::from_state(&state, 3, crc),
            Err(ChunkError::IndexOutOfRange { index: 3, total: 3 })
        );
    }

    #[test]
    fn malformed_chunks_are_named() {
        let state = [7u32; 40];
        let mut c = StateChunk::from_state(&state, 1, 0).unwrap();
        assert_eq!(c.data.len(), 8);
        c.total = 3;
        assert_eq!(
            c.validate(),
            Err(ChunkError::TotalMismatch {
                total: 3,
                expected: 2
            })
        );
        c.total = 2;
        c.index = 2;
        assert_eq!(
            c.validate(),
            Err(ChunkError::IndexOutOfRange { index: 2, total: 2 })
        );
        c.index = 0;
        assert_eq!(
            c.validate(),
            Err(ChunkError::LengthMismatch {
                index: 0,
                len: 8,
                expected: 32
            })
        );
        assert_eq!(
            c.validate_for(41),
            Err(ChunkError::WordsMismatch {
                words: 40,
                expected: 41
            })
        );
    }
}
