//! Reading input files within the stated limits: only regular files (or links to them), at most
//! [`crate::limits::MAX_INPUT_FILE_BYTES`] when read whole, failures as input errors naming the
//! file. Every reader of the input layer and above opens its files through here.

use std::path::Path;

use crate::error::{Error, Result};

/// Reads a whole input file, mapping I/O failures to an input error naming the file. Only
/// regular files (or links to them) are read: a device, FIFO, socket or folder is refused before
/// it is opened for reading, and at most [`crate::limits::MAX_INPUT_FILE_BYTES`] are read (a file
/// that grows while it is read is refused too).
pub fn read_input_file(path: &Path) -> Result<Vec<u8>> {
    use std::io::Read;
    let cannot = |err: std::io::Error| Error::input_file(path, "", format!("cannot read file ({err})"));
    let source = path.display().to_string();
    check_regular_file(path)?;
    let file = std::fs::File::open(path).map_err(cannot)?;
    // Checked again on the open file: the path may have been swapped since.
    let opened = file.metadata().map_err(cannot)?;
    if !opened.is_file() {
        return Err(Error::input_file(path, "", format!("a regular file (this is {})", file_kind(&opened))));
    }
    let limit = crate::limits::MAX_INPUT_FILE_BYTES;
    let mut bytes = Vec::with_capacity(opened.len().min(limit) as usize);
    file.take(limit + 1).read_to_end(&mut bytes).map_err(cannot)?;
    crate::limits::check_file_length(bytes.len() as u64, &source)?;
    Ok(bytes)
}

/// Refuses anything but a regular file (or a link to one) of at most
/// [`crate::limits::MAX_INPUT_FILE_BYTES`]; returns its length.
pub fn check_regular_file(path: &Path) -> Result<u64> {
    check_regular_file_up_to(path, crate::limits::MAX_INPUT_FILE_BYTES)
}

/// [`check_regular_file`] with its own length limit (streamed files, `limits`).
pub fn check_regular_file_up_to(path: &Path, limit: u64) -> Result<u64> {
    let meta =
        std::fs::metadata(path).map_err(|err| Error::input_file(path, "", format!("cannot read file ({err})")))?;
    if !meta.is_file() {
        return Err(Error::input_file(path, "", format!("a regular file (this is {})", file_kind(&meta))));
    }
    crate::limits::check_file_length_up_to(meta.len(), limit, &path.display().to_string())?;
    Ok(meta.len())
}

/// Opens an input file for one streaming pass (a CSV read row by row, a file hashed): regular
/// files of at most [`crate::limits::MAX_STREAMED_FILE_BYTES`] only (a device or FIFO is never
/// read); exit 2 naming the file when it cannot be read.
pub fn open_streamed(path: &Path) -> Result<std::fs::File> {
    check_regular_file_up_to(path, crate::limits::MAX_STREAMED_FILE_BYTES)?;
    std::fs::File::open(path).map_err(|err| Error::input_file(path, "", format!("cannot read file ({err})")))
}

/// What kind of file system object `meta` describes, in words.
pub fn file_kind(meta: &std::fs::Metadata) -> &'static str {
    let kind = meta.file_type();
    if kind.is_dir() {
        return "a folder";
    }
    if kind.is_symlink() {
        return "a symbolic link";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_block_device() || kind.is_char_device() {
            return "a device";
        }
        if kind.is_fifo() {
            return "a FIFO";
        }
        if kind.is_socket() {
            return "a socket";
        }
    }
    if kind.is_file() { "a regular file" } else { "not a regular file" }
}

/// Reads a whole input file as UTF-8 text (a leading byte-order mark is dropped).
pub fn read_input_text(path: &Path) -> Result<String> {
    let bytes = read_input_file(path)?;
    let text = String::from_utf8(bytes).map_err(|err| {
        Error::input_file(path, format!("byte {}", err.utf8_error().valid_up_to()), "valid UTF-8 text")
    })?;
    Ok(text.strip_prefix('\u{feff}').map(str::to_string).unwrap_or(text))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_regular_files_are_read() {
        let dir = tempfile::tempdir().unwrap();
        let err = read_input_file(dir.path()).unwrap_err().to_string();
        assert!(err.contains("a regular file (this is a folder)"), "{err}");
        #[cfg(unix)]
        {
            let err = read_input_file(Path::new("/dev/zero")).unwrap_err().to_string();
            assert!(err.contains("a regular file (this is a device)"), "{err}");
        }
        let file = dir.path().join("f.txt");
        std::fs::write(&file, b"ok").unwrap();
        assert_eq!(read_input_file(&file).unwrap(), b"ok");
    }
}
