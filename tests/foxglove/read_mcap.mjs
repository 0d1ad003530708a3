// Reads an MCAP log the way Foxglove does (@mcap/core's indexed reader, CRCs checked, chunks
// decompressed by @mcap/support's handlers, protobuf messages decoded from the schemas the log
// carries) and prints what it found as JSON: per topic the message count, schema and encodings;
// the entities of the first /arms/scene message; the first sample of each JSON topic.
//
//   node read_mcap.mjs LOG.mcap
import { open } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers, protobufFromBinaryDescriptor } from "@mcap/support";

const path = process.argv[2];
const handle = await open(path, "r");
const readable = {
  size: async () => BigInt((await handle.stat()).size),
  read: async (offset, length) => {
    const buffer = new Uint8Array(Number(length));
    await handle.read(buffer, 0, Number(length), Number(offset));
    return buffer;
  },
};
const reader = await McapIndexedReader.Initialize({
  readable,
  decompressHandlers: await loadDecompressHandlers(),
});
const topics = {};
const firstJson = {};
const decoders = new Map();
let sceneEntities = null;
for await (const message of reader.readMessages({ validateCrcs: true })) {
  const channel = reader.channelsById.get(message.channelId);
  const schema = reader.schemasById.get(channel.schemaId);
  const entry = (topics[channel.topic] ??= {
    count: 0,
    schema: schema?.name ?? "",
    schema_encoding: schema?.encoding ?? "",
    message_encoding: channel.messageEncoding,
  });
  entry.count += 1;
  if (channel.messageEncoding === "json" && !(channel.topic in firstJson)) {
    firstJson[channel.topic] = JSON.parse(new TextDecoder().decode(message.data));
  }
  if (channel.messageEncoding === "protobuf") {
    if (!decoders.has(schema.id)) {
      decoders.set(schema.id, protobufFromBinaryDescriptor(schema.data).lookupType(schema.name));
    }
    const decoded = decoders.get(schema.id).decode(message.data);
    if (channel.topic === "/arms/scene" && sceneEntities === null) {
      sceneEntities = decoded.entities.map((entity) => ({
        id: entity.id,
        frame_id: entity.frame_id,  // protobufFromBinaryDescriptor keeps the schema's field names
        cubes: entity.cubes.map((cube) => ({
          position: [cube.pose.position.x, cube.pose.position.y, cube.pose.position.z],
          size: [cube.size.x, cube.size.y, cube.size.z],
        })),
        cylinders: entity.cylinders.length,
      }));
    }
  }
}
const statistics = reader.statistics;
console.log(
  JSON.stringify({
    topics,
    first_json: firstJson,
    scene_entities: sceneEntities,
    statistics_message_count: statistics ? Number(statistics.messageCount) : null,
  }),
);
await handle.close();
