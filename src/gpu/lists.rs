//! Exact CSR neighbour lists on the GPU, shared by `gpu-quadtree` and `gpu-grid`, delivered
//! by id: a count pass writes each query's neighbour count, [`ListBuffers::encode_offsets`]
//! turns the counts into CSR offsets with the GPU prefix sum (by slot, and moved to each
//! particle's id, by id), fill passes write every list by slot at its offset (but for the
//! short lists a structure's count pass already kept, [`ListPasses::kept_lists`]), and
//! `shaders/lists_by_id.wgsl` writes them again by id, each mapped to ids (read from a
//! [`SlotTexture`] of the ids by slot) and sorted, so the host reads the harness's lists
//! (docs/design.md) and only checks that the ids are a permutation. No list has a capacity
//! and nothing runs twice. Where the lists of all queries do not fit one storage binding,
//! [`plan_batches`] splits the queries into batches whose lists each do, and the host maps
//! those slots to ids ([`SlotLists::by_id`]), so that the size of a check is bounded by host
//! memory, not by the adapter's binding limit. A [`SearchClock`] given
//! to [`neighbour_lists`] times each of its submissions on the GPU.

use crate::error::Error;
use crate::gpu::clock::SearchClock;
use crate::gpu::context::{GpuContext, dispatch_pass, storage_entry, uniform_entry};
use crate::gpu::scan::PrefixSum;
use crate::gpu::shader::{SORTING_NETWORKS, Shader};
use crate::gpu::slot_texture::SlotTexture;
use crate::gpu::sorting_network::NETWORKS;
use crate::neighbours::NeighbourLists;

/// `shaders/lists_by_id.wgsl`.
pub const SHADER: Shader = Shader {
    file: "lists_by_id.wgsl",
    body: include_str!("../../shaders/lists_by_id.wgsl"),
    libraries: &[SORTING_NETWORKS],
};

/// Mirrors `ByIdParameters` in `shaders/lists_by_id.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ByIdParameters {
    /// Slots with lists (the queries).
    pub queries: u32,
    /// Neighbours a query the count pass kept ([`ListPasses::kept_lists`]; 0: none kept).
    pub kept_capacity: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding1: u32,
    /// Keeps the layout of the WGSL struct.
    pub _padding2: u32,
}

/// The tiers of long lists, each sorted by its own network of [`NETWORKS`] (all but the
/// first, which sorts the short lists in the pass over every list).
const LONG_LIST_TIERS: usize = NETWORKS.len() - 1;

/// Binding indices of `shaders/lists_by_id.wgsl`.
mod binding {
    pub const PARAMETERS: u32 = 0;
    pub const IDS: u32 = 1;
    pub const SLOT_COUNTS: u32 = 2;
    pub const ID_OFFSETS: u32 = 3;
    pub const SLOT_OFFSETS: u32 = 4;
    pub const SLOT_LISTS: u32 = 5;
    pub const ID_OFFSETS_IN: u32 = 6;
    pub const ID_LISTS: u32 = 7;
    pub const SLOT_OF_ID: u32 = 8;
    pub const SLOT_OF_ID_IN: u32 = 9;
    pub const ID_TEXTURE: u32 = 10;
    pub const KEPT_LISTS: u32 = 11;
    pub const LONG_LISTS: u32 = 12;
    pub const LONG_LIST_COUNT: u32 = 13;
    pub const LONG_LIST_DISPATCH: u32 = 14;
}

/// CSR neighbour lists by query, as the count, scan and fill passes wrote them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SlotLists {
    /// `offsets[q]..offsets[q + 1]` index query `q`'s entries; one more than the queries.
    pub offsets: Vec<u32>,
    /// The neighbours of every query, in the order the finder found them.
    pub slots: Vec<u32>,
}

impl SlotLists {
    /// The neighbours of query `q`.
    pub fn of(&self, q: usize) -> &[u32] {
        &self.slots[self.offsets[q] as usize..self.offsets[q + 1] as usize]
    }
}

impl SlotLists {
    /// The lists by id, given the id in each slot: checks that the ids are a permutation
    /// (a re-ordering or a sort that broke one is an error of `finder`).
    pub fn by_id(&self, id_of_slot: &[u32], finder: &str) -> Result<NeighbourLists, Error> {
        let slot_of_id = slot_of_id(id_of_slot, finder)?;
        let counts: Vec<u32> = slot_of_id
            .iter()
            .map(|&slot| self.of(slot as usize).len() as u32)
            .collect();
        Ok(NeighbourLists::from_counts(&counts, |id, out| {
            let slots = self.of(slot_of_id[id] as usize);
            for (entry, &slot) in out.iter_mut().zip(slots) {
                *entry = id_of_slot[slot as usize];
            }
        }))
    }
}

/// The most neighbours per query a structure's count pass keeps for the lists by id to read
/// ([`ListPasses::kept_lists`]): more than
/// an SPH particle has (about 30 to 60) and than a splash's dense pool (about 95), so that a
/// fill rarely searches again. The sorting networks of `shaders/lists_by_id.wgsl` (up to 128)
/// sort them.
const SCRATCH_CAPACITY: u64 = 128;

/// The most bytes the kept lists take: 1 GiB, 64 neighbours a query at 4M particles.
const SCRATCH_BYTES: u64 = 1 << 30;

/// Scratch capacities below this are not worth a buffer: the fill then always searches.
const SMALLEST_SCRATCH: u64 = 16;

/// Neighbours per query that a count pass keeps for `particles` particles within one
/// binding of `largest` bytes and in 1 GiB (`SCRATCH_BYTES`): 128, fewer where that does not
/// fit, 0 (none kept) below 16.
pub fn scratch_capacity(particles: u64, largest: u64) -> u32 {
    let fits = largest.min(SCRATCH_BYTES) / (particles.max(1) * size_of::<u32>() as u64);
    let capacity = fits.min(SCRATCH_CAPACITY);
    if capacity < SMALLEST_SCRATCH {
        0
    } else {
        capacity as u32
    }
}

/// The slot of each id, given the id in each slot; an error of `finder` where the ids are no
/// permutation (a re-ordering or a sort that broke one).
pub fn slot_of_id(id_of_slot: &[u32], finder: &str) -> Result<Vec<u32>, Error> {
    let n = id_of_slot.len();
    let mut slot_of_id = vec![u32::MAX; n];
    for (slot, &id) in id_of_slot.iter().enumerate() {
        match slot_of_id.get_mut(id as usize) {
            Some(entry) if *entry == u32::MAX => *entry = slot as u32,
            _ => {
                return Err(Error::Finder {
                    finder: finder.into(),
                    reason: format!(
                        "the particle order is no permutation at slot {slot} (id {id})"
                    ),
                });
            }
        }
    }
    Ok(slot_of_id)
}

/// A run of queries whose lists are filled by one pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Batch {
    /// The first query.
    pub first: u32,
    /// One past the last query.
    pub end: u32,
    /// The CSR offset of the first query's list: where the batch's buffer begins.
    pub base: u32,
    /// List entries of the whole batch.
    pub entries: u64,
}

/// Splits the queries of `offsets` into consecutive batches of at most `largest` list
/// entries each, as few as possible; a single list longer than `largest` cannot be filled.
pub fn plan_batches(offsets: &[u32], largest: u64) -> Result<Vec<Batch>, String> {
    let queries = offsets.len().saturating_sub(1);
    let mut batches = Vec::new();
    let mut first = 0;
    while first < queries {
        let base = offsets[first];
        let fits = offsets[first..].partition_point(|&o| (o - base) as u64 <= largest);
        let end = first + fits - 1;
        if end == first {
            return Err(format!(
                "query {first} alone has {} neighbours, more than one storage binding holds ({largest})",
                offsets[first + 1] - base
            ));
        }
        batches.push(Batch {
            first: first as u32,
            end: end as u32,
            base,
            entries: (offsets[end] - base) as u64,
        });
        first = end;
    }
    Ok(batches)
}

/// The buffers of list mode: offsets with their scan, room for one batch of lists, and the
/// same lists by id with their offsets and the passes that write them.
pub struct ListBuffers {
    queries: u32,
    /// The counts, then their exclusive scan: one more entry than the queries, the last the
    /// total.
    pub offsets: wgpu::Buffer,
    prefix_sum: PrefixSum,
    /// One batch of lists.
    pub slots: wgpu::Buffer,
    /// The counts moved to their particles' ids, then scanned: the offsets of the lists by id.
    pub id_offsets: wgpu::Buffer,
    id_prefix_sum: PrefixSum,
    /// The lists by id, each sorted ascending: the same room as [`Self::slots`].
    pub id_lists: wgpu::Buffer,
    /// The slot of each id, noted as the counts move to their ids.
    slot_of_id: wgpu::Buffer,
    by_id_parameters: wgpu::Buffer,
    /// The scatter of counts to ids, the pass that writes the lists by id, the plan of the
    /// long lists' dispatches and the pass of each tier of long lists, bound to the finder's
    /// ids and counts and to these buffers.
    by_id: Option<[(wgpu::ComputePipeline, wgpu::BindGroup); 3 + LONG_LIST_TIERS]>,
    /// The particles whose lists a tier's network sorts (room for every query in each tier),
    /// each tier's count, and the indirect dispatch over each (`shaders/lists_by_id.wgsl`).
    long_lists: wgpu::Buffer,
    long_list_count: wgpu::Buffer,
    long_list_dispatch: wgpu::Buffer,
    /// The finder's ids by slot that [`Self::bind_by_id`] bound, and their copy that the
    /// lists by id read the neighbours' ids from (`shaders/lists_by_id.wgsl` says why).
    ids: Option<wgpu::Buffer>,
    id_texture: SlotTexture,
    room: u64,
}

impl ListBuffers {
    /// Offsets for `queries` queries and room for one list entry; an error naming `finder`
    /// when the device's textures are too small for the ids' copy.
    pub fn new(context: &GpuContext, finder: &str, queries: u32) -> Result<Self, Error> {
        let id_texture = SlotTexture::new(
            context,
            finder,
            "ids by slot texture",
            wgpu::TextureFormat::R32Uint,
            queries,
        )?;
        let offsets = context.zeroed_buffer::<u32>("neighbour offsets", queries as usize + 1);
        let prefix_sum = PrefixSum::new(context, &offsets, queries + 1);
        let id_offsets =
            context.zeroed_buffer::<u32>("neighbour offsets by id", queries as usize + 1);
        let id_prefix_sum = PrefixSum::new(context, &id_offsets, queries + 1);
        Ok(Self {
            queries,
            offsets,
            prefix_sum,
            slots: context.zeroed_buffer::<u32>("neighbour slots", 1),
            id_offsets,
            id_prefix_sum,
            id_lists: context.zeroed_buffer::<u32>("neighbour ids", 1),
            slot_of_id: context.zeroed_buffer::<u32>("slot of id", queries.max(1) as usize),
            by_id_parameters: context.uniform_buffer(
                "lists by id parameters",
                &ByIdParameters {
                    queries,
                    kept_capacity: 0,
                    _padding1: 0,
                    _padding2: 0,
                },
            ),
            by_id: None,
            long_lists: context
                .zeroed_buffer::<u32>("long lists", LONG_LIST_TIERS * queries.max(1) as usize),
            long_list_count: context.zeroed_buffer::<u32>("long list counts", LONG_LIST_TIERS),
            long_list_dispatch: context.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("long list dispatches"),
                size: (3 * LONG_LIST_TIERS * size_of::<u32>()) as u64,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::INDIRECT,
                mapped_at_creation: false,
            }),
            ids: None,
            id_texture,
            room: 1,
        })
    }

    /// Binds the by-id passes to the finder's `ids` (by slot) and `counts`, the lists its
    /// count pass `kept` (the buffer and the capacity, [`ListPasses::kept_lists`]) and the
    /// current list buffers; again after [`Self::reserve`] replaced them.
    pub fn bind_by_id(
        &mut self,
        context: &GpuContext,
        ids: &wgpu::Buffer,
        counts: &wgpu::Buffer,
        kept: Option<(&wgpu::Buffer, u32)>,
    ) {
        use binding::*;
        let (kept_lists, kept_capacity) = match kept {
            Some((buffer, capacity)) => (buffer.clone(), capacity),
            None => (context.zeroed_buffer::<u32>("no kept lists", 1), 0),
        };
        let parameters = ByIdParameters {
            queries: self.queries,
            kept_capacity,
            _padding1: 0,
            _padding2: 0,
        };
        context
            .queue
            .write_buffer(&self.by_id_parameters, 0, bytemuck::bytes_of(&parameters));
        let module = context.shader(&SHADER);
        let pass = |entry: &str, storage: &[(u32, &wgpu::Buffer, bool)]| {
            context.entry_pass(
                &module,
                entry,
                (PARAMETERS, &self.by_id_parameters),
                storage,
            )
        };
        // The pass of `NETWORKS[network]`: the first sorts in the pass over every list, each
        // other in the pass of its tier of long lists. Its lists are all kept where the kept
        // capacity is at least its longest.
        let by_id_pass = |entry: &str, network: u32| {
            self.lists_by_id_pass(
                context,
                &module,
                entry,
                &kept_lists,
                kept_capacity >= NETWORKS[network as usize].longest,
                network.checked_sub(1),
            )
        };
        self.by_id = Some([
            pass(
                "scatter_counts",
                &[
                    (IDS, ids, true),
                    (SLOT_COUNTS, counts, true),
                    (ID_OFFSETS, &self.id_offsets, false),
                    (SLOT_OF_ID, &self.slot_of_id, false),
                    (LONG_LISTS, &self.long_lists, false),
                    (LONG_LIST_COUNT, &self.long_list_count, false),
                ],
            ),
            by_id_pass("lists_by_id", 0),
            pass(
                "plan_long_lists",
                &[
                    (LONG_LIST_COUNT, &self.long_list_count, false),
                    (LONG_LIST_DISPATCH, &self.long_list_dispatch, false),
                ],
            ),
            by_id_pass("long_lists_by_id", 1),
            by_id_pass("long_lists_by_id", 2),
            by_id_pass("long_lists_by_id", 3),
        ]);
        self.ids = Some(ids.clone());
    }

    /// A pass that writes lists by id (`entry`: `lists_by_id`, or `long_lists_by_id` for
    /// `long_tier`): the buffers it reads and writes, and the texture of ids;
    /// `network_lists_kept` when every list its network sorts is one the count pass kept.
    fn lists_by_id_pass(
        &self,
        context: &GpuContext,
        module: &wgpu::ShaderModule,
        entry: &str,
        kept_lists: &wgpu::Buffer,
        network_lists_kept: bool,
        long_tier: Option<u32>,
    ) -> (wgpu::ComputePipeline, wgpu::BindGroup) {
        use binding::*;
        let storage = [
            (LONG_LISTS, &self.long_lists, false),
            (LONG_LIST_COUNT, &self.long_list_count, false),
            (KEPT_LISTS, kept_lists, true),
            (SLOT_OF_ID_IN, &self.slot_of_id, true),
            (SLOT_OFFSETS, &self.offsets, true),
            (SLOT_LISTS, &self.slots, true),
            (ID_OFFSETS_IN, &self.id_offsets, true),
            (ID_LISTS, &self.id_lists, false),
        ];
        let mut entries = vec![uniform_entry(PARAMETERS)];
        entries.extend(
            storage
                .iter()
                .map(|&(binding, _, read_only)| storage_entry(binding, read_only)),
        );
        entries.push(SlotTexture::layout_entry_of(
            ID_TEXTURE,
            wgpu::TextureFormat::R32Uint,
        ));
        let layout = context.bind_group_layout(entry, &entries);
        let buffers: Vec<(u32, &wgpu::Buffer)> =
            std::iter::once((PARAMETERS, &self.by_id_parameters))
                .chain(
                    storage
                        .iter()
                        .map(|&(binding, buffer, _)| (binding, buffer)),
                )
                .collect();
        let texture = vec![self.id_texture.entry(ID_TEXTURE)];
        let group = context.bind_buffers_and(entry, &layout, &buffers, texture);
        (
            context.compute_pipeline(
                entry,
                module,
                entry,
                &layout,
                &[
                    (
                        "NETWORK_LISTS_KEPT",
                        f64::from(u8::from(network_lists_kept)),
                    ),
                    ("TIER", f64::from(long_tier.unwrap_or(0))),
                ],
            ),
            group,
        )
    }

    /// Records one by-id pass over every query.
    fn dispatch_by_id(&self, encoder: &mut wgpu::CommandEncoder, which: usize, label: &str) {
        let pass = &self.by_id.as_ref().expect("bound before use")[which];
        dispatch_pass(encoder, label, pass, self.queries);
    }

    /// Records the copy of `counts` (one per query) into the offsets and their scan, and the
    /// same counts moved to their ids and scanned into the offsets by id.
    pub fn encode_offsets(&self, encoder: &mut wgpu::CommandEncoder, counts: &wgpu::Buffer) {
        let bytes = self.queries as u64 * size_of::<u32>() as u64;
        if bytes > 0 {
            encoder.copy_buffer_to_buffer(counts, 0, &self.offsets, 0, bytes);
        }
        encoder.clear_buffer(&self.offsets, bytes, Some(size_of::<u32>() as u64));
        self.prefix_sum.encode(encoder);
        // Cleared first, so that ids that are no permutation leave no stale count behind.
        encoder.clear_buffer(&self.id_offsets, 0, None);
        encoder.clear_buffer(&self.long_list_count, 0, None);
        self.dispatch_by_id(encoder, 0, "scatter counts to ids");
        self.id_prefix_sum.encode(encoder);
    }

    /// Records the pass that writes every list by id, sorted, from the lists by slot of the
    /// last fill; it writes nothing unless that fill held every list.
    pub fn encode_by_id(&self, encoder: &mut wgpu::CommandEncoder) {
        let ids = self.ids.as_ref().expect("bound before use");
        self.id_texture.encode_copy(encoder, ids);
        self.dispatch_by_id(encoder, 1, "lists by id");
        let passes = self.by_id.as_ref().expect("bound before use");
        dispatch_pass(encoder, "plan long lists", &passes[2], 1);
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("long lists by id"),
            timestamp_writes: None,
        });
        for (tier, (pipeline, group)) in passes[3..].iter().enumerate() {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, group, &[]);
            let offset = (3 * tier * size_of::<u32>()) as u64;
            pass.dispatch_workgroups_indirect(&self.long_list_dispatch, offset);
        }
    }

    /// The scanned offsets by slot (waits for the GPU); a total past 32 bits is an error.
    pub fn read_offsets(&self, context: &GpuContext, finder: &str) -> Result<Vec<u32>, Error> {
        let offsets: Vec<u32> =
            context.read_buffer(finder, &self.offsets, self.queries as usize + 1)?;
        refuse_overflow(&offsets, finder)?;
        Ok(offsets)
    }

    /// The lists by id that [`Self::encode_by_id`] wrote (waits for the GPU), after checking
    /// that `ids` (the finder's, by slot) hold a permutation: the offsets, then the `entries`
    /// ids, each read straight into the vector it is returned in.
    pub fn read_by_id(
        &self,
        context: &GpuContext,
        finder: &str,
        ids: &wgpu::Buffer,
    ) -> Result<NeighbourLists, Error> {
        let (id_of_slot, offsets) = self.read_id_offsets(context, finder, ids)?;
        self.read_id_lists(context, finder, &id_of_slot, offsets)
    }

    /// The finder's ids by slot and the offsets by id, in one copy and one wait; a total past
    /// 32 bits is an error.
    fn read_id_offsets(
        &self,
        context: &GpuContext,
        finder: &str,
        ids: &wgpu::Buffer,
    ) -> Result<(Vec<u32>, Vec<u32>), Error> {
        let n = self.queries as usize;
        let [id_of_slot, offsets] = context
            .read_words(finder, &[(ids, n), (&self.id_offsets, n + 1)])?
            .try_into()
            .expect("two reads");
        refuse_overflow(&offsets, finder)?;
        Ok((id_of_slot, offsets))
    }

    /// The lists by id at `offsets` (read by [`Self::read_id_offsets`]), once `id_of_slot` is
    /// known to be a permutation (else the offsets and lists by id mean nothing).
    fn read_id_lists(
        &self,
        context: &GpuContext,
        finder: &str,
        id_of_slot: &[u32],
        offsets: Vec<u32>,
    ) -> Result<NeighbourLists, Error> {
        slot_of_id(id_of_slot, finder)?;
        let entries = *offsets.last().unwrap() as usize;
        let ids = context.read_buffer(finder, &self.id_lists, entries)?;
        Ok(NeighbourLists { offsets, ids })
    }

    /// Makes room for `entries` list entries (the next power of two, within `largest`), by
    /// slot and by id; true when the buffers were replaced and bind groups over them must be
    /// rebuilt.
    pub fn reserve(&mut self, context: &GpuContext, entries: u64, largest: u64) -> bool {
        if self.room >= entries {
            return false;
        }
        self.room = entries.next_power_of_two().min(largest).max(entries);
        self.slots = context.zeroed_buffer::<u32>("neighbour slots", self.room as usize);
        self.id_lists = context.zeroed_buffer::<u32>("neighbour ids", self.room as usize);
        true
    }

    /// The first `entries` list entries of the last fill (waits for the GPU).
    pub fn read_slots(
        &self,
        context: &GpuContext,
        finder: &str,
        entries: u64,
    ) -> Result<Vec<u32>, Error> {
        context.read_buffer(finder, &self.slots, entries as usize)
    }
}

/// Scanned offsets whose total ran past 32 bits (the scan saturates there) are an error.
fn refuse_overflow(offsets: &[u32], finder: &str) -> Result<(), Error> {
    if *offsets.last().unwrap() == u32::MAX {
        return Err(Error::Finder {
            finder: finder.into(),
            reason: format!(
                "{} queries have {} or more neighbour pairs, more than 32-bit list offsets index",
                offsets.len() - 1,
                u32::MAX
            ),
        });
    }
    Ok(())
}

/// A GPU finder whose lists come from a count pass and fill passes over batches of queries:
/// what [`neighbour_lists`] drives.
pub trait ListPasses {
    /// The context its buffers live on.
    fn context(&self) -> std::sync::Arc<GpuContext>;
    /// Its registry name, for errors.
    fn finder(&self) -> &'static str;
    /// Queries (active particles).
    fn queries(&self) -> u32;
    /// The id of the particle in each slot, as the search leaves them.
    fn ids(&self) -> &wgpu::Buffer;
    /// Its list buffers, `None` until lists are first asked for.
    fn lists(&self) -> Option<&ListBuffers>;
    /// The same, to make or grow them.
    fn lists_mut(&mut self) -> &mut Option<ListBuffers>;
    /// Rebuilds the bind groups after the list buffers were made or replaced.
    fn bind_lists(&mut self);
    /// Records what the search needs before its count pass (a tree build, a sort by cell).
    fn encode_structure(&self, encoder: &mut wgpu::CommandEncoder);
    /// What [`Self::encode_structure`] is called among a search's device phases.
    fn structure_phase(&self) -> &'static str;
    /// Records the count pass, after [`Self::encode_structure`].
    fn encode_count(&self, encoder: &mut wgpu::CommandEncoder);
    /// Where the count pass writes one count per query.
    fn counts(&self) -> &wgpu::Buffer;
    /// Restricts the next fill pass to `batch`; `None` restores every query for the other
    /// passes.
    fn set_batch(&mut self, batch: Option<Batch>);
    /// Records the fill pass over the current batch (a structure may leave out the queries
    /// whose lists its count pass already kept where the lists by id read them).
    fn encode_fill(&self, encoder: &mut wgpu::CommandEncoder);
    /// The lists the count pass kept, where a structure keeps them: a buffer of `capacity`
    /// slots a query, every list of at most `capacity` neighbours at `slot * capacity`, in
    /// the order the fill would write it. The lists by id then read those lists there, and
    /// the fill leaves them out unless [`Self::set_fill_copies_kept`] asks for them.
    fn kept_lists(&self) -> Option<(&wgpu::Buffer, u32)> {
        None
    }
    /// Whether the next fills also write the kept lists into the lists by slot (when the
    /// host maps the lists to ids itself, in batches).
    fn set_fill_copies_kept(&mut self, copies: bool) {
        let _ = copies;
    }
}

/// Makes sure `passes` has list buffers with room for `entries` entries, rebinding when they
/// change.
fn reserve<P: ListPasses>(passes: &mut P, entries: u64, largest: u64) -> Result<(), Error> {
    let context = passes.context();
    let (finder, queries) = (passes.finder(), passes.queries());
    let (ids, counts) = (passes.ids().clone(), passes.counts().clone());
    let kept = passes
        .kept_lists()
        .map(|(buffer, capacity)| (buffer.clone(), capacity));
    let lists = passes.lists_mut();
    let created = lists.is_none();
    if created {
        *lists = Some(ListBuffers::new(&context, finder, queries)?);
    }
    let lists = lists.as_mut().unwrap();
    if lists.reserve(&context, entries, largest) || created {
        let kept = kept.as_ref().map(|(buffer, capacity)| (buffer, *capacity));
        lists.bind_by_id(&context, &ids, &counts, kept);
        passes.bind_lists();
    }
    Ok(())
}

/// Every query's neighbours as CSR lists by id, each sorted ascending: the count pass, the
/// GPU prefix sum, fill passes in batches of at most `largest` entries, then (where one batch
/// held them all) the lists by id written on the GPU. Never truncated, never run twice. With
/// a `clock`, each submission is one of its spans (the search's device time), divided into
/// the structure's phase ([`ListPasses::structure_phase`]), `count`, `offsets`, `fill` and
/// `lists by id`. The caller restarts the clock before it: a finder may first time work of
/// its own in it (a quadtree finder's re-ordering).
///
/// Where an earlier search left room for lists (buffers are kept between calls, sized from
/// the last total), the fill of every query and the lists by id are recorded in the count's
/// submission: one submission per search, and the reads. A list that does not fit that room
/// is left out by the shader, and when the total shows that some were, the batches below fill
/// again.
pub fn neighbour_lists<P: ListPasses>(
    passes: &mut P,
    largest: u64,
    mut clock: Option<&mut SearchClock>,
) -> Result<NeighbourLists, Error> {
    let (context, finder) = (passes.context(), passes.finder());
    reserve(passes, 1, largest)?;
    // Room left by an earlier search, and within one binding as this call counts it.
    let room = passes.lists().unwrap().room;
    let in_one = room > 1 && room <= largest;
    // The lists by id read the kept lists where the count pass left them.
    passes.set_fill_copies_kept(false);
    let mut encoder = context.device.create_command_encoder(&Default::default());
    if let Some(clock) = clock.as_deref_mut() {
        clock.open(&mut encoder);
    }
    passes.encode_structure(&mut encoder);
    end_phase(&mut clock, &mut encoder, passes.structure_phase(), false);
    passes.encode_count(&mut encoder);
    end_phase(&mut clock, &mut encoder, "count", false);
    let lists = passes.lists().unwrap();
    lists.encode_offsets(&mut encoder, passes.counts());
    end_phase(&mut clock, &mut encoder, "offsets", !in_one);
    if in_one {
        // The count pass's parameters already cover every query from CSR offset 0.
        passes.encode_fill(&mut encoder);
        end_phase(&mut clock, &mut encoder, "fill", false);
        lists.encode_by_id(&mut encoder);
        end_phase(&mut clock, &mut encoder, "lists by id", true);
    }
    context.submit_and_wait(finder, encoder)?;
    let lists = passes.lists().unwrap();
    if in_one {
        // The offsets by id give the total (the same as by slot, when the ids are a
        // permutation: checked before the lists are read).
        let (id_of_slot, offsets) = lists.read_id_offsets(&context, finder, passes.ids())?;
        if *offsets.last().unwrap() as u64 <= room {
            return lists.read_id_lists(&context, finder, &id_of_slot, offsets);
        }
    }
    let offsets = lists.read_offsets(&context, finder)?;
    fill_in_batches(passes, largest, clock, offsets)
}

/// Stamps the end of `phase` in `encoder` where the search has a `clock`, and with it the end
/// of the submission's span where `last`.
fn end_phase(
    clock: &mut Option<&mut SearchClock>,
    encoder: &mut wgpu::CommandEncoder,
    phase: &'static str,
    last: bool,
) {
    match clock.as_deref_mut() {
        Some(clock) if last => clock.close(encoder, phase),
        Some(clock) => clock.mark(encoder, phase),
        None => {}
    }
}

/// The fill passes of [`neighbour_lists`] over batches of queries planned from `offsets`, one
/// submission each; one batch is then written by id on the GPU, several are mapped to ids by
/// the host.
fn fill_in_batches<P: ListPasses>(
    passes: &mut P,
    largest: u64,
    mut clock: Option<&mut SearchClock>,
    offsets: Vec<u32>,
) -> Result<NeighbourLists, Error> {
    let (context, finder) = (passes.context(), passes.finder());
    let batches = plan_batches(&offsets, largest).map_err(|reason| Error::Finder {
        finder: finder.into(),
        reason,
    })?;
    let whole = batches.len() <= 1;
    // Batches are mapped to ids by the host, from the lists by slot alone.
    passes.set_fill_copies_kept(!whole);
    let mut slots: Vec<u32> = Vec::new();
    for batch in batches {
        reserve(passes, batch.entries, largest)?;
        passes.set_batch(Some(batch));
        let mut encoder = context.device.create_command_encoder(&Default::default());
        if let Some(clock) = clock.as_deref_mut() {
            clock.open(&mut encoder);
        }
        passes.encode_fill(&mut encoder);
        end_phase(&mut clock, &mut encoder, "fill", !whole);
        if whole {
            passes.lists().unwrap().encode_by_id(&mut encoder);
            end_phase(&mut clock, &mut encoder, "lists by id", true);
        }
        let done = context.submit_and_wait(finder, encoder);
        passes.set_batch(None);
        done?;
        if whole {
            break;
        }
        let lists = passes.lists().unwrap();
        let read = lists.read_slots(&context, finder, batch.entries)?;
        if slots.is_empty() {
            slots = read;
        } else {
            slots.extend(read);
        }
    }
    let lists = passes.lists().unwrap();
    if whole {
        return lists.read_by_id(&context, finder, passes.ids());
    }
    let id_of_slot = context.read_buffer(finder, passes.ids(), passes.queries() as usize)?;
    SlotLists { offsets, slots }.by_id(&id_of_slot, finder)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_count_pass_keeps_what_one_binding_holds_or_nothing() {
        assert_eq!(scratch_capacity(1000, u64::MAX), 128);
        // 1 GiB at the most: 128 a query at 2M particles, 64 at 4M.
        assert_eq!(scratch_capacity(1 << 21, u64::MAX), 128);
        assert_eq!(scratch_capacity(1 << 22, u64::MAX), 64);
        // 1,048,576 particles in 128 MiB: 32 each; 4,194,304: 8, too few to be worth it.
        assert_eq!(scratch_capacity(1 << 20, 128 << 20), 32);
        assert_eq!(scratch_capacity(1 << 22, 128 << 20), 0);
        assert_eq!(scratch_capacity(8, 128), 0);
    }

    #[test]
    fn batches_cover_every_query_once_within_the_room() {
        let counts = [3u32, 0, 5, 2, 2, 0, 0, 4, 1];
        let mut offsets = vec![0];
        for c in counts {
            offsets.push(offsets.last().unwrap() + c);
        }
        for largest in [5u64, 6, 9, 100] {
            let batches = plan_batches(&offsets, largest).unwrap();
            let mut next = 0;
            for batch in &batches {
                assert_eq!(batch.first, next);
                assert!(batch.end > batch.first && batch.entries <= largest);
                assert_eq!(batch.base, offsets[batch.first as usize]);
                next = batch.end;
            }
            assert_eq!(next as usize, counts.len());
            // As few as possible: no two neighbours would fit together.
            for pair in batches.windows(2) {
                let together = offsets[pair[1].end as usize] - pair[0].base;
                assert!(together as u64 > largest, "{largest}: {pair:?}");
            }
        }
        assert_eq!(plan_batches(&offsets, 100).unwrap().len(), 1);
        assert!(
            plan_batches(&offsets, 4)
                .unwrap_err()
                .contains("query 2 alone has 5")
        );
        assert!(plan_batches(&[0], 1).unwrap().is_empty());
    }
}
