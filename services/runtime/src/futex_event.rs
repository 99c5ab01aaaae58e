//! The wake-up between pipeline stages: iceoryx2's event service with a futex in the
//! listener's shared memory instead of a unix datagram socket.
//!
//! iceoryx2 0.10's recommended inter-process event (`iceoryx2_cal::event::recommended::Ipc`)
//! signals through a unix datagram socket per listener: a notify is a `sendto`, a wake-up a
//! `recvfrom` and a drain another `recvfrom` that ends in `EAGAIN`, and our wait a `ppoll`
//! on top (docs/performance.md, "Where a hop's time goes"). iceoryx2-cal's semaphore event
//! needs a single futex, but its `timed_wait` polls (`sem_trywait` and `sched_yield`, then
//! 100 µs and 10 ms sleeps), which a 1 kHz loop must not do.
//!
//! [`FutexEvent`] keeps everything of iceoryx2's event but the trigger: the listener's
//! management storage (iceoryx2's POSIX shared memory, created and removed by iceoryx2 with
//! the listener, dead-node cleanup included) holds a [`FutexMgmt`]: a counter the notifier
//! increments and a flag the waiter raises before it sleeps. A notify is one atomic add and,
//! only when the listener sleeps, one `FUTEX_WAKE`; a wait is one `FUTEX_WAIT` with a
//! relative `CLOCK_MONOTONIC` timeout (an hrtimer, not jiffies). Nothing polls, nothing
//! spins: a wait that wakes without a new count (a signal or a spurious wake-up) sleeps
//! again until its own deadline.
//!
//! [`Service`] is iceoryx2's `ipc::Service` with this event; every EFDS port uses it.
//! Publish-subscribe services are unchanged, so processes on `ipc::Service` (the Python
//! binding, outside tools) still exchange samples with the pipeline. Their event ports do
//! not connect to ours: a foreign notifier finds no socket at our listeners, and our
//! notifier refuses a listener whose storage does not carry [`FUTEX_MAGIC`].
//!
//! A futex-based listener has no file descriptor, so it cannot join a WaitSet; no EFDS
//! stage waits on more than one listener.

use core::fmt::Debug;
use core::mem::MaybeUninit;
use core::ptr::NonNull;
use core::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use core::time::Duration;

use iceoryx2_bb_elementary_traits::testing::abandonable::Abandonable;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use iceoryx2_bb_lock_free::mpmc::counting_bit_set::RelocatableCountingBitSet;
use iceoryx2_bb_system_types::file_name::FileName;
use iceoryx2_bb_system_types::path::Path;
use iceoryx2_cal::dynamic_storage::{posix_shared_memory, DynamicStorage};
use iceoryx2_cal::event::common::EventImpl;
use iceoryx2_cal::event::event_state::EventState;
use iceoryx2_cal::event::trigger::{Configuration, HandlerInterface, State, WaiterInterface};
use iceoryx2_cal::event::{
    ListenerCreateError, ListenerWaitError, NotifierNotifyError, NotifierOpenError,
};
use iceoryx2_cal::named_concept::{NamedConceptPathHintRemoveError, NamedConceptRemoveError};

/// Marks a listener storage written by [`FutexWaiter`] ("EFDSFUTX" in ASCII, and the
/// layout's version in the low byte). A notifier opens only storages that carry it.
pub const FUTEX_MAGIC: u64 = 0x4546_4453_4655_5401;

/// What a futex listener keeps in its shared management storage.
#[derive(Debug)]
#[repr(C)]
pub struct FutexMgmt {
    /// [`FUTEX_MAGIC`] once initialised.
    magic: AtomicU64,
    /// Incremented by every notify; the futex word.
    counter: AtomicU32,
    /// 1 while the listener is (about to be) asleep on `counter`.
    sleeping: AtomicU32,
}

// SAFETY: plain atomics, no pointers: valid in every process that maps the storage.
unsafe impl ZeroCopySend for FutexMgmt {}

/// The iceoryx2 event concept with the futex trigger, for [`Service`].
pub type FutexEvent =
    EventImpl<RelocatableCountingBitSet, FutexMgmt, FutexStorage, FutexHandle, FutexWaiter>;

/// The listener's management storage (iceoryx2's POSIX shared memory).
pub type FutexStorage = posix_shared_memory::Storage<State<RelocatableCountingBitSet, FutexMgmt>>;

fn futex_wake(word: &AtomicU32) {
    // SAFETY: a valid, aligned u32 in shared memory; FUTEX_WAKE only reads the address.
    unsafe {
        libc::syscall(
            libc::SYS_futex,
            word.as_ptr(),
            libc::FUTEX_WAKE,
            1,
            core::ptr::null::<libc::timespec>(),
        );
    }
}

/// Sleep while `word` holds `expected`, at most `timeout` (none: forever). Returns the
/// errno (0 when woken).
fn futex_wait(word: &AtomicU32, expected: u32, timeout: Option<Duration>) -> i32 {
    let timespec = timeout.map(|t| libc::timespec {
        tv_sec: t.as_secs() as libc::time_t,
        tv_nsec: libc::c_long::from(t.subsec_nanos() as i32),
    });
    let timeout_ptr = timespec
        .as_ref()
        .map_or(core::ptr::null(), |t| t as *const libc::timespec);
    // SAFETY: a valid, aligned u32 in shared memory and a valid (or null) relative timeout;
    // FUTEX_WAIT without FUTEX_PRIVATE_FLAG because the word is shared between processes.
    let rc = unsafe {
        libc::syscall(
            libc::SYS_futex,
            word.as_ptr(),
            libc::FUTEX_WAIT,
            expected,
            timeout_ptr,
        )
    };
    if rc == 0 {
        0
    } else {
        std::io::Error::last_os_error().raw_os_error().unwrap_or(0)
    }
}

fn monotonic_now() -> Duration {
    Duration::from_nanos(crate::clock::monotonic_ns())
}

/// The notifying side: one per connection of a notifier to a listener.
#[derive(Debug)]
pub struct FutexHandle {
    mgmt: NonNull<FutexMgmt>,
}

// SAFETY: the pointer is into the listener's shared storage, which the enclosing iceoryx2
// handle keeps mapped for as long as this exists; only atomics are accessed through it.
unsafe impl Send for FutexHandle {}
// SAFETY: as above; every access is atomic.
unsafe impl Sync for FutexHandle {}

impl Abandonable for FutexHandle {
    unsafe fn abandon_in_place(_this: NonNull<Self>) {}
}

impl FutexHandle {
    fn mgmt(&self) -> &FutexMgmt {
        // SAFETY: see the Send impl: the storage outlives the handle.
        unsafe { self.mgmt.as_ref() }
    }
}

impl<E: EventState, Storage: DynamicStorage<State<E, FutexMgmt>>>
    HandlerInterface<E, FutexMgmt, Storage> for FutexHandle
{
    fn open(
        _name: &FileName,
        _config: &Configuration,
        mgmt: &FutexMgmt,
    ) -> Result<Self, NotifierOpenError> {
        if mgmt.magic.load(Ordering::Acquire) != FUTEX_MAGIC {
            // Not (yet) a futex listener: a listener of another event kind on the same
            // service, or one whose initialisation has not finished.
            return Err(NotifierOpenError::InternalFailure);
        }
        Ok(Self {
            mgmt: NonNull::from(mgmt),
        })
    }

    fn notify(&self) -> Result<(), NotifierNotifyError> {
        let mgmt = self.mgmt();
        // SeqCst on both sides (with the waiter's store of `sleeping` and load of
        // `counter`): either the waiter sees the new count or this sees it sleeping.
        mgmt.counter.fetch_add(1, Ordering::SeqCst);
        if mgmt.sleeping.load(Ordering::SeqCst) != 0 {
            futex_wake(&mgmt.counter);
        }
        Ok(())
    }
}

/// The listening side: owns the storage's [`FutexMgmt`] and remembers the last count it
/// consumed.
#[derive(Debug)]
pub struct FutexWaiter {
    mgmt: NonNull<FutexMgmt>,
    consumed: AtomicU32,
}

// SAFETY: as for FutexHandle; `consumed` is an atomic of this process.
unsafe impl Send for FutexWaiter {}
// SAFETY: as above.
unsafe impl Sync for FutexWaiter {}

impl Abandonable for FutexWaiter {
    unsafe fn abandon_in_place(_this: NonNull<Self>) {}
}

impl FutexWaiter {
    fn mgmt(&self) -> &FutexMgmt {
        // SAFETY: the waiter lives inside iceoryx2's Waiter, beside the storage it points into.
        unsafe { self.mgmt.as_ref() }
    }

    /// Take a new count if there is one.
    fn take(&self) -> bool {
        let now = self.mgmt().counter.load(Ordering::SeqCst);
        self.consumed.swap(now, Ordering::Relaxed) != now
    }

    /// Sleep until a new count, `deadline` (monotonic) or a signal.
    fn wait_until(&self, deadline: Option<Duration>) -> Result<(), ListenerWaitError> {
        let mgmt = self.mgmt();
        loop {
            if self.take() {
                return Ok(());
            }
            let timeout = match deadline {
                None => None,
                Some(deadline) => {
                    let now = monotonic_now();
                    if now >= deadline {
                        return Ok(());
                    }
                    Some(deadline - now)
                }
            };
            mgmt.sleeping.store(1, Ordering::SeqCst);
            let seen = mgmt.counter.load(Ordering::SeqCst);
            let errno = if seen == self.consumed.load(Ordering::Relaxed) {
                futex_wait(&mgmt.counter, seen, timeout)
            } else {
                0
            };
            mgmt.sleeping.store(0, Ordering::SeqCst);
            match errno {
                libc::EINTR => return Err(ListenerWaitError::InterruptSignal),
                // Woken, the count moved before the sleep, or the timeout passed: the
                // loop decides.
                0 | libc::EAGAIN | libc::ETIMEDOUT => {}
                _ => return Err(ListenerWaitError::InternalFailure),
            }
        }
    }
}

impl<E: EventState, Storage: DynamicStorage<State<E, FutexMgmt>>>
    WaiterInterface<E, FutexMgmt, Storage> for FutexWaiter
{
    const IS_FILE_DESCRIPTOR_BASED: bool = false;

    unsafe fn remove(
        _name: &FileName,
        _config: &Configuration,
    ) -> Result<bool, NamedConceptRemoveError> {
        // Nothing outside the management storage, which iceoryx2 removes itself.
        Ok(true)
    }

    fn remove_path_hint(_value: &Path) -> Result<(), NamedConceptPathHintRemoveError> {
        Ok(())
    }

    fn create(
        _name: &FileName,
        _config: &Configuration,
        mgmt: &mut MaybeUninit<FutexMgmt>,
    ) -> Result<Self, ListenerCreateError> {
        let written = mgmt.write(FutexMgmt {
            magic: AtomicU64::new(0),
            counter: AtomicU32::new(0),
            sleeping: AtomicU32::new(0),
        });
        written.magic.store(FUTEX_MAGIC, Ordering::Release);
        Ok(Self {
            mgmt: NonNull::from(&*written),
            consumed: AtomicU32::new(0),
        })
    }

    fn try_wait(&self) -> Result<(), ListenerWaitError> {
        self.take();
        Ok(())
    }

    fn timed_wait(&self, timeout: Duration) -> Result<(), ListenerWaitError> {
        self.wait_until(Some(monotonic_now() + timeout))
    }

    fn blocking_wait(&self) -> Result<(), ListenerWaitError> {
        self.wait_until(None)
    }

    fn empty_buffer(&self) -> Result<(), ListenerWaitError> {
        self.take();
        Ok(())
    }
}

/// iceoryx2's `ipc::Service` with [`FutexEvent`] as its event: every other building block
/// is the recommended inter-process one, so publish-subscribe services are shared with
/// `ipc::Service` processes.
#[derive(Debug, Clone)]
pub struct Service {}

impl iceoryx2::service::Service for Service {
    type StaticStorage = iceoryx2_cal::static_storage::recommended::Ipc;
    type ConfigSerializer = iceoryx2_cal::serialize::recommended::Recommended;
    type PersistentDynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
        iceoryx2_cal::dynamic_storage::recommended::PersistentIpc<T>;
    type Bag = iceoryx2_cal::bag::recommended::Recommended;
    type DynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
        iceoryx2_cal::dynamic_storage::recommended::Ipc<T>;
    type ServiceNameHasher = iceoryx2_cal::hash::recommended::Recommended;
    type SharedMemory = iceoryx2_cal::shared_memory::recommended::Ipc<
        iceoryx2_cal::shm_allocator::pool_allocator::PoolAllocator,
    >;
    type ResizableSharedMemory = iceoryx2_cal::resizable_shared_memory::recommended::Ipc<
        iceoryx2_cal::shm_allocator::pool_allocator::PoolAllocator,
    >;
    type Connection = iceoryx2_cal::zero_copy_connection::recommended::Ipc;
    type Event = FutexEvent;
    type Monitoring = iceoryx2_cal::monitoring::recommended::Ipc;
    type Reactor = iceoryx2_cal::reactor::recommended::Ipc;
    type ArcThreadSafetyPolicy<T: Send + Debug + Abandonable> =
        iceoryx2_cal::arc_sync_policy::single_threaded::SingleThreaded<T>;
    type BlackboardMgmt<KeyType: Send + Sync + Debug + ZeroCopySend + 'static> =
        iceoryx2_cal::dynamic_storage::recommended::Ipc<KeyType>;
    type BlackboardPayload = iceoryx2_cal::shared_memory::recommended::Ipc<
        iceoryx2_cal::shm_allocator::bump_allocator::BumpAllocator,
    >;
    type UniqueId = iceoryx2::unique_id_generator::unique_system_id::UniqueSystemId;
}

impl iceoryx2::service::internal::ServiceInternal<Service> for Service {}

#[cfg(test)]
mod tests {
    use super::Service as Futex;
    use super::*;
    use iceoryx2::prelude::*;
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;

    fn name(tag: &str) -> ServiceName {
        ServiceName::new(&format!("efds-unit-futex-{tag}-{}", std::process::id())).unwrap()
    }

    fn node<S: iceoryx2::service::Service>() -> Node<S> {
        set_log_level(LogLevel::Error);
        NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<S>()
            .unwrap()
    }

    fn event<S: iceoryx2::service::Service>(
        node: &Node<S>,
        name: &ServiceName,
    ) -> iceoryx2::service::port_factory::event::PortFactory<S> {
        node.service_builder(name)
            .event()
            .event_id_max_value(1)
            .open_or_create()
            .unwrap()
    }

    /// A notify before the wait is kept: the wait returns at once with it; a second wait
    /// then times out with nothing.
    #[test]
    fn a_notify_before_the_wait_is_not_lost_and_is_taken_once() {
        let node = node::<Futex>();
        let service = event(&node, &name("before"));
        let listener = service.listener_builder().create().unwrap();
        let notifier = service.notifier_builder().create().unwrap();
        assert_eq!(notifier.notify().unwrap(), 1, "one listener connected");
        let started = std::time::Instant::now();
        assert_eq!(
            listener.timed_wait(|_| {}, Duration::from_secs(5)).unwrap(),
            1
        );
        assert!(
            started.elapsed() < Duration::from_secs(5),
            "did not sleep to the timeout"
        );
        assert_eq!(
            listener
                .timed_wait(|_| {}, Duration::from_millis(2))
                .unwrap(),
            0,
            "the notification was taken once"
        );
        // Several notifies before a wait are one wake-up that counts them all.
        for _ in 0..3 {
            notifier.notify().unwrap();
        }
        assert_eq!(listener.try_wait(|_| {}).unwrap(), 3);
        assert_eq!(listener.try_wait(|_| {}).unwrap(), 0);
    }

    /// Two threads ping-pong 5 000 times through two futex events, each wait with a 10 s
    /// timeout: a lost wake-up would show as a wait that comes back empty, and none may.
    /// (A VM stall of 150 ms cannot reach the timeout.)
    #[test]
    fn ping_pong_loses_no_wake_up() {
        const ROUNDS: usize = 5_000;
        let node = node::<Futex>();
        let ping = event(&node, &name("ping"));
        let pong = event(&node, &name("pong"));
        let ping_listener = ping.listener_builder().create().unwrap();
        let pong_notifier = pong.notifier_builder().create().unwrap();
        let ping_name = name("ping");
        let pong_name = name("pong");
        let ready = Arc::new(AtomicBool::new(false));
        let ready_in_thread = Arc::clone(&ready);
        let echo = std::thread::spawn(move || {
            let node = super::tests::node::<Futex>();
            let ping = event(&node, &ping_name);
            let pong = event(&node, &pong_name);
            let pong_listener = pong.listener_builder().create().unwrap();
            let ping_notifier = ping.notifier_builder().create().unwrap();
            ready_in_thread.store(true, Ordering::SeqCst);
            let mut empty = 0;
            for _ in 0..ROUNDS {
                if pong_listener
                    .timed_wait(|_| {}, Duration::from_secs(10))
                    .unwrap()
                    == 0
                {
                    empty += 1;
                }
                ping_notifier.notify().unwrap();
            }
            empty
        });
        while !ready.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(1));
        }
        let mut empty = 0;
        for _ in 0..ROUNDS {
            pong_notifier.notify().unwrap();
            if ping_listener
                .timed_wait(|_| {}, Duration::from_secs(10))
                .unwrap()
                == 0
            {
                empty += 1;
            }
        }
        assert_eq!(
            empty, 0,
            "a wait of the main thread came back without a notification"
        );
        assert_eq!(
            echo.join().unwrap(),
            0,
            "a wait of the echo thread came back without a notification"
        );
    }

    /// The timeout is a real sleep of about its length (an hrtimer, not jiffies and not a
    /// poll): the median of 20 waits of 2 ms is at least 2 ms and below 2 jiffies of this
    /// VM (8 ms); medians, so a stall does not decide.
    #[test]
    fn a_timed_wait_without_notify_sleeps_for_its_timeout() {
        let node = node::<Futex>();
        let service = event(&node, &name("timeout"));
        let listener = service.listener_builder().create().unwrap();
        let mut waits: Vec<Duration> = (0..20)
            .map(|_| {
                let started = std::time::Instant::now();
                assert_eq!(
                    listener
                        .timed_wait(|_| {}, Duration::from_millis(2))
                        .unwrap(),
                    0
                );
                started.elapsed()
            })
            .collect();
        waits.sort();
        let median = waits[waits.len() / 2];
        assert!(median >= Duration::from_millis(2), "median wait {median:?}");
        assert!(median < Duration::from_millis(8), "median wait {median:?}");
    }

    /// A notifier of iceoryx2's own socket event (the Python binding's, any `ipc::Service`
    /// process) finds no socket at our listener: it connects to nothing, and our listener
    /// is not woken (docs/python.md), while our own notifier still wakes it.
    #[test]
    fn a_socket_notifier_on_the_same_service_does_not_wake_a_futex_listener() {
        let service_name = name("foreign-notifier");
        let our_node = node::<Futex>();
        let our_service = event(&our_node, &service_name);
        let listener = our_service.listener_builder().create().unwrap();
        let ipc_node = node::<ipc::Service>();
        let ipc_service = event(&ipc_node, &service_name);
        let socket_notifier = ipc_service.notifier_builder().create().unwrap();
        for _ in 0..3 {
            assert_eq!(
                socket_notifier.notify().unwrap(),
                0,
                "no connection to a futex listener"
            );
        }
        assert_eq!(
            listener
                .timed_wait(|_| {}, Duration::from_millis(5))
                .unwrap(),
            0
        );
        let our_notifier = our_service.notifier_builder().create().unwrap();
        our_notifier.notify().unwrap();
        assert_eq!(
            listener.timed_wait(|_| {}, Duration::from_secs(5)).unwrap(),
            1
        );
    }

    /// A listener of iceoryx2's own socket event on the same service is not touched by our
    /// notifier (its storage has no FUTEX_MAGIC), and still works with its own notifier.
    #[test]
    fn a_socket_listener_on_the_same_service_is_left_alone() {
        let service_name = name("foreign");
        let ipc_node = node::<ipc::Service>();
        let ipc_service = event(&ipc_node, &service_name);
        let socket_listener = ipc_service.listener_builder().create().unwrap();
        let our_node = node::<Futex>();
        let our_service = event(&our_node, &service_name);
        let our_notifier = our_service.notifier_builder().create().unwrap();
        for _ in 0..3 {
            assert_eq!(
                our_notifier.notify().unwrap(),
                0,
                "no connection to a socket listener"
            );
        }
        assert_eq!(socket_listener.try_wait(|_| {}).unwrap(), 0);
        let socket_notifier = ipc_service.notifier_builder().create().unwrap();
        socket_notifier.notify().unwrap();
        assert_eq!(
            socket_listener
                .timed_wait(|_| {}, Duration::from_secs(5))
                .unwrap(),
            1,
            "the socket listener's own notifications still arrive"
        );
    }
}
