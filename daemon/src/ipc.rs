//! Placeholder: being written by the IPC engineer (overwrite freely).
