"""Read a Hexapod recording with the independent PyPI `mcap` reader and print what it found.

Usage: read_recording.py FILE.mcap [--no-index]
Prints one JSON object: per-topic message counts, first/last log times (ns), schema names,
the number of messages decoded (protobuf with mcap-protobuf-support, JSON with Python's own),
the URDF on /robot_description and the attachments by name.
"""
import json
import sys

from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory


class JsonDecoderFactory(McapDecoderFactory):
    def decoder_for(self, message_encoding, schema):
        return json.loads if message_encoding == "json" else None


def main(path, use_index):
    counts = {}
    schemas = {}
    decoded = 0
    first = last = None
    urdf = None
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory(), JsonDecoderFactory()])
        if use_index:
            summary = reader.get_summary()
            stats = summary.statistics
            indexed = {summary.channels[c].topic: n for c, n in stats.channel_message_counts.items()}
        else:
            indexed = None
        for schema, channel, message, proto in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            schemas[channel.topic] = schema.name
            decoded += 1
            first = message.log_time if first is None else min(first, message.log_time)
            last = message.log_time if last is None else max(last, message.log_time)
            if channel.topic == "/leg/L2/state" and counts[channel.topic] == 1:
                assert hasattr(proto, "phase") and hasattr(proto, "foot"), proto
            if channel.topic == "/robot_description":
                urdf = proto["data"]
        attachments = {a.name: a.data.decode() for a in reader.iter_attachments()} if use_index else None
    # The whole file again, record by record, with CRC validation.
    with open(path, "rb") as f:
        records = sum(1 for _ in StreamReader(f, validate_crcs=True).records)
    print(json.dumps({"counts": counts, "indexed": indexed, "schemas": schemas, "decoded": decoded,
                      "first_log_time": first, "last_log_time": last, "records": records,
                      "urdf": urdf, "attachments": attachments}))


if __name__ == "__main__":
    main(sys.argv[1], "--no-index" not in sys.argv)
