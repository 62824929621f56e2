//! A fixed-capacity ring of the most recent values: the history the online observer and the
//! detection queue keep without allocating.

/// The last `N` values pushed (or fewer, until `N` have been).
#[derive(Debug, Clone, Copy)]
pub struct Ring<T: Copy, const N: usize> {
    buf: [T; N],
    /// Slot the next push writes.
    next: usize,
    len: usize,
}

impl<T: Copy, const N: usize> Ring<T, N> {
    /// An empty ring; `fill` only initialises the storage.
    pub fn new(fill: T) -> Self {
        Self { buf: [fill; N], next: 0, len: 0 }
    }

    pub const fn capacity(&self) -> usize {
        N
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn is_full(&self) -> bool {
        self.len == N
    }

    /// Appends `value`, dropping the oldest once full.
    pub fn push(&mut self, value: T) {
        self.buf[self.next] = value;
        self.next = (self.next + 1) % N;
        self.len = (self.len + 1).min(N);
    }

    /// The value pushed `age` pushes ago: 0 is the newest.
    pub fn back(&self, age: usize) -> Option<T> {
        (age < self.len).then(|| self.buf[(self.next + N - 1 - age) % N])
    }

    /// Removes and returns the oldest value (FIFO use).
    pub fn pop_oldest(&mut self) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        let value = self.buf[(self.next + N - self.len) % N];
        self.len -= 1;
        Some(value)
    }

    /// Forgets every value.
    pub fn clear(&mut self) {
        self.len = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::Ring;

    #[test]
    fn keeps_the_newest_n() {
        let mut r = Ring::<u32, 3>::new(0);
        assert_eq!(r.back(0), None);
        for v in 1..=5 {
            r.push(v);
        }
        assert_eq!((r.back(0), r.back(1), r.back(2), r.back(3)), (Some(5), Some(4), Some(3), None));
        assert_eq!(r.pop_oldest(), Some(3));
        assert_eq!(r.pop_oldest(), Some(4));
        r.push(6);
        assert_eq!((r.pop_oldest(), r.pop_oldest(), r.pop_oldest()), (Some(5), Some(6), None));
        r.push(7);
        r.clear();
        assert!(r.is_empty());
    }
}
