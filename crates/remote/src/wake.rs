//! Zenoh delivers on its own threads; the endpoint waits in an iceoryx2
//! WaitSet. An [`Inbox`] joins the two: a callback queues what arrived and
//! writes a byte to a pipe the WaitSet watches.

use iceoryx2::prelude::*;
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Arc;

/// The read end of the pipe, for a WaitSet.
#[derive(Debug)]
pub struct PipeEnd(FileDescriptor);

impl FileDescriptorBased for PipeEnd {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.0
    }
}

impl SynchronousMultiplexing for PipeEnd {}

/// Both ends of the pipe, closed when the last user goes.
struct Pipe {
    read: i32,
    write: i32,
}

impl Drop for Pipe {
    fn drop(&mut self) {
        // SAFETY: both descriptors are ours, opened by pipe2, closed once.
        unsafe {
            libc::close(self.read);
            libc::close(self.write);
        }
    }
}

/// Where Zenoh's callbacks post to.
pub struct Mailbox<T> {
    queue: Sender<T>,
    pipe: Arc<Pipe>,
}

impl<T> Clone for Mailbox<T> {
    fn clone(&self) -> Self {
        Self {
            queue: self.queue.clone(),
            pipe: self.pipe.clone(),
        }
    }
}

impl<T> Mailbox<T> {
    /// Queues `item` and wakes the endpoint. Dropped silently once the
    /// endpoint has gone.
    pub fn post(&self, item: T) {
        if self.queue.send(item).is_ok() {
            let byte = 1u8;
            // SAFETY: a one-byte write to our non-blocking pipe; a full pipe
            // (EAGAIN) is already readable, which is all the byte is for.
            unsafe { libc::write(self.pipe.write, (&byte as *const u8).cast(), 1) };
        }
    }
}

/// What the endpoint reads from.
pub struct Inbox<T> {
    queue: Receiver<T>,
    pipe: Arc<Pipe>,
    end: PipeEnd,
}

impl<T> Inbox<T> {
    pub fn new() -> anyhow::Result<(Self, Mailbox<T>)> {
        let mut fds = [-1; 2];
        // SAFETY: pipe2 writes two descriptors into `fds`.
        if unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_NONBLOCK | libc::O_CLOEXEC) } != 0 {
            anyhow::bail!(
                "cannot create the endpoint's pipe: {}",
                std::io::Error::last_os_error()
            );
        }
        let pipe = Arc::new(Pipe {
            read: fds[0],
            write: fds[1],
        });
        let end = PipeEnd(
            FileDescriptor::non_owning_new(fds[0])
                .ok_or_else(|| anyhow::anyhow!("pipe2 gave an invalid descriptor"))?,
        );
        let (queue, receiver) = channel();
        Ok((
            Self {
                queue: receiver,
                pipe: pipe.clone(),
                end,
            },
            Mailbox { queue, pipe },
        ))
    }

    /// The pipe's read end, to attach to a WaitSet.
    pub fn waitable(&self) -> &PipeEnd {
        &self.end
    }

    /// Everything queued so far; empties the pipe first, so a post that
    /// comes after this call wakes the WaitSet again.
    pub fn take(&self) -> impl Iterator<Item = T> + '_ {
        let mut sink = [0u8; 256];
        // SAFETY: reading into a local buffer from our non-blocking pipe.
        while unsafe { libc::read(self.pipe.read, sink.as_mut_ptr().cast(), sink.len()) } > 0 {}
        self.queue.try_iter()
    }
}
